"""Snakemake adapter: rule dem_prepare (relaxation + hydrostatic servo -> level 00)."""

import logging

from flowup.dem.stage import prepare
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
script_log(sm)
# a SLURM profile names the MPI launcher as the job's `mpi` resource ("srun"); locally
# it is unset and LIGGGHTS runs under mpirun (see docs/cluster.md)
launcher = sm.resources.get("mpi") or None
res = prepare(sm.input.data, sm.params.dem, sm.output.restart, sm.output.snapshot,
              sm.output.liggghts_log, sm.output.deck, ranks=sm.threads,
              case=sm.wildcards.case, wildcards=dict(sm.wildcards), launcher=launcher)
s = res.snapshot
logging.info("case %s level 00: %d steps, %.1f s LIGGGHTS (%d ranks), wall stress %s Pa, "
             "reservo %d", sm.wildcards.case, s.steps, res.wall_time, sm.threads,
             s.wall_stress.round(1).tolist(), res.reservo)
for xdmf in write_stage_viewables(sm.config, "dem", [sm.output.snapshot]):
    logging.info("ParaView: %s", xdmf)
