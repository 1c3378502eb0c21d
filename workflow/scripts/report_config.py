"""Snakemake adapter: results/config.yaml, the merged config of the run."""

from pathlib import Path

from flowup.io import write_atomic
from flowup.workflow_log import script_log

script_log(snakemake)
write_atomic(Path(snakemake.output[0]), lambda tmp: tmp.write_text(snakemake.params.text))
