"""Snakemake adapter: Carman-Kozeny fits with data and 95 % band (paper Fig. 15)."""

from flowup.report.build import make_ck_figure
from flowup.workflow_log import script_log

script_log(snakemake)
parent = list(snakemake.input.parent_table)
make_ck_figure(
    snakemake.input.table,
    snakemake.input.fit,
    snakemake.wildcards.case,
    snakemake.output.png,
    viscosity=float(snakemake.params.viscosity),
    paper=snakemake.params.paper or None,
    parent_table_path=parent[0] if parent else None,
)
