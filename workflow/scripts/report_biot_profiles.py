"""Snakemake adapter: u, p, eta, kappa profiles of one Biot study (paper Fig. 16)."""

from flowup.report.build import make_biot_profiles
from flowup.workflow_log import script_log

script_log(snakemake)
make_biot_profiles(snakemake.input[0], snakemake.wildcards.study, snakemake.output.png)
