"""Adapter: a Biot study YAML -> profiles (HDF5) + metrics (JSON)."""

import logging

from flowup.biot import load_study
from flowup.biot.io import write_metrics, write_result
from flowup.io import provenance
from flowup.workflow_log import script_log

script_log(snakemake)
study = load_study(snakemake.input.study)
result = study.run()
prov = provenance(wildcards=dict(snakemake.wildcards), config=study.config)
write_result(result, snakemake.output.h5, prov, study.config)
write_metrics(result, snakemake.output.json, prov, name=study.name)
logging.info("study %s done", study.name)
