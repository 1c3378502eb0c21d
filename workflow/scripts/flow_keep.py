"""Rule flow_keep_fields: keep the full Stokes solution of a snapshot named in
``flow.keep_fields`` (thin adapter): a hard link to the temp() file flow_stokes wrote (no
second copy on disk; a copy where links are impossible), plus its ParaView sidecar."""

from flowup.flow.io import keep_fields
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
how = keep_fields(sm.input[0], sm.output[0])
log.info("kept %s as %s (%s)", sm.input[0], sm.output[0], how)
for xdmf in write_stage_viewables(sm.config, "flow", sm.output):
    log.info("ParaView: %s", xdmf)
