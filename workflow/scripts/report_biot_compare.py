"""Snakemake adapter: several Biot studies at one time (paper Fig. 17, Table 4 variants)."""

from flowup.report.build import make_biot_comparison
from flowup.workflow_log import script_log

script_log(snakemake)
make_biot_comparison(
    dict(snakemake.input.items()),
    snakemake.output.png,
    t=float(snakemake.params.time),
    title=snakemake.params.title,
)
