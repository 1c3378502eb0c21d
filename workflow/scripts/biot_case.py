"""Adapter: Example 6.1 driven by one case's fitted kappa(eta) -> HDF5 + JSON."""

import logging

import yaml

from flowup.biot import load_study
from flowup.biot.io import write_metrics, write_result
from flowup.biot.study import case_study
from flowup.fit.io import read_fit
from flowup.io import provenance
from flowup.workflow_log import script_log

script_log(snakemake)
case = snakemake.wildcards.case
with open(snakemake.input.study) as fh:
    base = yaml.safe_load(fh)
fit = read_fit(snakemake.input.fit).mean
study = load_study(case_study(base, fit, name=f"case_{case}"))
result = study.run()
prov = provenance(case=case, wildcards=dict(snakemake.wildcards), config=study.config)
write_result(result, snakemake.output.h5, prov, study.config)
write_metrics(result, snakemake.output.json, prov, name=study.name)
logging.info("case %s: exponent %s", case, study.config["permeability"]["exponent"])
