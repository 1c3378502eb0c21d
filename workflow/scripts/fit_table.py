"""Adapter: upscale artifacts of a case -> fit table (CSV + HDF5)."""

import logging

from flowup.fit.io import build_table, record_from_conductivity, write_table
from flowup.io import provenance
from flowup.workflow_log import script_log

script_log(snakemake)
case = snakemake.wildcards.case
# Derived cases also list their parent's snapshots (removal_set 0) as the reference rows.
records = [record_from_conductivity(p, case=case) for p in snakemake.input.parent]
records += [record_from_conductivity(p, case=case) for p in snakemake.input.own]
table = build_table(records)
inputs = {"inputs": list(snakemake.input), "version": snakemake.params.version}
prov = provenance(case=case, wildcards=dict(snakemake.wildcards), config=inputs)
write_table(table, snakemake.output.csv, snakemake.output.h5, prov)
bad = table.loc[~table["converged"], "snap"].tolist()
logging.info("table of %d rows written; not converged: %s", len(table), bad or "none")
