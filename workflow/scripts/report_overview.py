"""Snakemake adapter: all cases on one figure (paper Fig. 7)."""

from flowup.report.build import make_overview
from flowup.workflow_log import script_log

script_log(snakemake)
cases = list(snakemake.params.cases)
make_overview(
    dict(zip(cases, snakemake.input.tables, strict=True)),
    snakemake.output.png,
    viscosity=dict(snakemake.params.viscosity),
    paper=snakemake.params.paper or None,
)
