"""Snakemake adapter: rule dem_removal_sets (nested sphere-removal index sets)."""

import logging

from flowup.dem.stage import write_removal_sets
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
script_log(sm)
sets = write_removal_sets(sm.output[0], list(sm.input), sm.params.removal,
                          case=sm.wildcards.case, wildcards=dict(sm.wildcards))
logging.info("case %s: removal set sizes %s", sm.wildcards.case, [len(s) for s in sets])
