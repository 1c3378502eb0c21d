"""Snakemake adapter: sphere-removal sets of a derived case (paper Fig. 12)."""

from flowup.report.build import make_removal_figure
from flowup.workflow_log import script_log

script_log(snakemake)
make_removal_figure(
    snakemake.input.table,
    snakemake.input.parent_table,
    snakemake.wildcards.case,
    snakemake.params.parent,
    snakemake.output.png,
    viscosity=float(snakemake.params.viscosity),
    paper=snakemake.params.paper or None,
)
