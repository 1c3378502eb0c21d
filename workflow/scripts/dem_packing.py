"""Snakemake adapter: rule dem_packing (initial overlapping packing -> LIGGGHTS data file)."""

import logging

from flowup.dem.stage import write_packing
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
script_log(sm)
pk = write_packing(sm.output.data, sm.params.dem)
logging.info("case %s: %d spheres, nominal porosity %.6f", sm.wildcards.case, pk.n,
             pk.nominal_porosity)
