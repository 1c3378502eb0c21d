"""Rule richardson_estimate: coarse + fine K of a case's listed snapshots -> Richardson
estimate of K and of its discretization error (thin adapter, flowup.upscale.richardson)."""

import logging

from flowup.io import provenance
from flowup.upscale.io import read_conductivity, richardson_entry, write_richardson
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.richardson)
entries = []
for coarse, fine in zip(sm.input.coarse, sm.input.fine, strict=True):
    e = richardson_entry(read_conductivity(coarse), read_conductivity(fine), cfg["order"])
    level = logging.INFO if e["converged"] else logging.WARNING
    log.log(level, "snap %s: ratio %.4f, order %g, porosity %.5f -> %.5f, K_diag fine "
            "%s m^2/(Pa s), extrapolated %s, relative error of fine %s, converged %s",
            e["snap"], e["ratio"], e["order"], *e["porosity"],
            e["K_diag"].fine.tolist(), e["K_diag"].extrapolated.tolist(),
            e["K_diag"].relative_error_fine.round(5).tolist(), e["converged"])
    entries.append(e)
write_richardson(sm.output.h5, sm.output.csv, entries, provenance_attrs=provenance(
    case=sm.wildcards.case, wildcards=dict(sm.wildcards.items()), config=cfg))
log.info("wrote %s and %s", sm.output.h5, sm.output.csv)
