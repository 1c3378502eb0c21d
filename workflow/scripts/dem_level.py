"""Snakemake adapter: rule dem_level (one oedometric load level, chained by restart files)."""

import logging

from flowup.dem.stage import run_level
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
script_log(sm)
# a SLURM profile names the MPI launcher as the job's `mpi` resource ("srun"); locally
# it is unset and LIGGGHTS runs under mpirun (see docs/cluster.md)
launcher = sm.resources.get("mpi") or None
res = run_level(sm.input.restart, sm.input.snapshot, sm.params.dem, sm.params.snapshot,
                sm.output.restart, sm.output.snapshot, sm.output.liggghts_log,
                sm.output.deck, ranks=sm.threads, case=sm.wildcards.case,
                wildcards=dict(sm.wildcards), launcher=launcher)
s = res.snapshot
logging.info("case %s level %s (%s kPa, %s): %d steps, %.1f s LIGGGHTS (%d ranks), "
             "top-wall stress %.6g Pa, reservo %d", sm.wildcards.case, sm.wildcards.level,
             s.load_kpa, s.attrs["branch"], s.steps, res.wall_time, sm.threads,
             s.wall_stress[5], res.reservo)
for xdmf in write_stage_viewables(sm.config, "dem", [sm.output.snapshot]):
    logging.info("ParaView: %s", xdmf)
