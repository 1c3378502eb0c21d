"""Snakemake adapter: rule dem_remove (apply one removal set to one parent snapshot)."""

import logging

from flowup.dem.stage import remove_spheres
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
script_log(sm)
snap = remove_spheres(sm.input.sets, sm.input.parent, int(sm.wildcards.removal_set),
                      sm.output[0], case=sm.wildcards.case, wildcards=dict(sm.wildcards))
logging.info("case %s snap %sr%s: %d spheres left", sm.wildcards.case, sm.wildcards.level,
             sm.wildcards.removal_set, len(snap.radii))
for xdmf in write_stage_viewables(sm.config, "dem", [sm.output[0]]):
    logging.info("ParaView: %s", xdmf)
