"""Snakemake adapter: sphere sections of a snapshot and velocity slices (paper Fig. 5)."""

from flowup.report.build import make_assembly_figure, make_flow_figure
from flowup.workflow_log import script_log

script_log(snakemake)
case = snakemake.wildcards.case
make_assembly_figure(snakemake.input.snapshot, snakemake.output.assembly, case)
make_flow_figure(
    dict(zip(snakemake.params.labels, snakemake.input.stokes, strict=True)),
    snakemake.output.flow,
    f"({case}) Stokes flow along {snakemake.params.axis}",
)
