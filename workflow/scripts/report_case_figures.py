"""Snakemake adapter: load-porosity, load-K, porosity-K of one case."""

from flowup.report.build import make_case_figures
from flowup.workflow_log import script_log

log = script_log(snakemake)
case = snakemake.wildcards.case
make_case_figures(
    snakemake.input.table,
    case,
    {k: snakemake.output[k] for k in ("load_porosity", "load_K", "porosity_K")},
    viscosity=float(snakemake.params.viscosity),
    paper=snakemake.params.paper or None,
)
log.info("paper reference: %s", snakemake.params.paper or "not found")
