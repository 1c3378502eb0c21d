"""Snakemake adapter: results/summary.md and summary.html (tables beside the paper's)."""

from pathlib import Path

from flowup.report.build import make_summary
from flowup.workflow_log import script_log

script_log(snakemake)
cases = list(snakemake.params.cases)
p = snakemake.params
make_summary(
    dict(zip(cases, snakemake.input.tables, strict=True)),
    dict(zip(cases, snakemake.input.fits, strict=True)),
    snakemake.output.md,
    snakemake.output.html,
    biot_example_paths={Path(f).stem: f for f in p.biot_examples} if p.biot_examples else None,
    biot_case_paths={Path(f).stem: f for f in p.biot_cases},
    stokes_paths={tuple(k.split("/")): f
                  for k, f in zip(p.stokes_keys, snakemake.input.stokes, strict=True)},
    viscosity=dict(p.viscosity),
    paper=p.paper or None,
    provenance={
        "config_hash": p.config_hash,
        "profile": p.profile,
        "flowup_version (workflow)": p.version,
    },
    figures=list(p.figures),
    richardson_paths=dict(zip(p.richardson_cases, snakemake.input.richardson, strict=True)),
    comparison_paths=dict(zip(p.comparison_cases, snakemake.input.comparison, strict=True)),
)
