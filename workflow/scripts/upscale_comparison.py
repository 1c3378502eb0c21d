"""Rule comparison_table: K of the same snapshots under several conventions -> one table
with the factor between them (thin adapter, flowup.upscale.io.write_comparison)."""

from flowup.io import provenance
from flowup.upscale.io import read_conductivity, write_comparison
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.comparison)
table = write_comparison(
    sm.output.h5, sm.output.csv, [read_conductivity(p) for p in sm.input],
    provenance_attrs=provenance(case=sm.wildcards.case,
                                wildcards=dict(sm.wildcards.items()), config=cfg),
)
log.info("\n%s", table.to_string())
log.info("wrote %s and %s", sm.output.h5, sm.output.csv)
