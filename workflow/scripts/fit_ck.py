"""Adapter: fit table -> Carman-Kozeny fits (JSON + HDF5)."""

import logging

from flowup.fit import fit_table, reference_state
from flowup.fit.io import read_table, write_fit
from flowup.io import provenance
from flowup.workflow_log import script_log

script_log(snakemake)
cfg = snakemake.params.fit
table = read_table(snakemake.input.table)
# eta0: the loading-branch snapshot at eta0_load_kpa of the case itself, or of its parent.
reference = reference_state(read_table(snakemake.input.eta0_table), cfg["eta0_load_kpa"], "L")
fits = fit_table(table, reference=reference)
prov = provenance(case=snakemake.wildcards.case, wildcards=dict(snakemake.wildcards), config=cfg)
write_fit(fits, snakemake.output.json, snakemake.output.h5, prov)
m = fits.mean
logging.info("C1=%.4g alpha1=%.4f C2=%.4g alpha2=%.4f eta0=%s (%d rows, %d excluded; mean of %s)",
             m.C1, m.alpha1, m.C2, m.alpha2, m.eta0, fits.n_rows, fits.n_excluded,
             ", ".join(fits.mean_of))
