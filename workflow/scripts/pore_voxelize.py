"""Rule pore_voxelize: DEM snapshot -> rule-I solid grid (thin adapter, see flowup.pore)."""

import time

from flowup.dem.snapshot import read_snapshot
from flowup.io import provenance
from flowup.pore import voxel_grid, voxelize
from flowup.pore.io import write_solid
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.pore)
snap = read_snapshot(sm.input[0])
anchor = cfg["grid_anchor"]
grid = voxel_grid(snap.box_lo, snap.box_hi, cfg["grid_n"], anchor=anchor,
                  spacing=cfg["spacing"])
log.info("%s: %d spheres, box %s .. %s m", sm.input[0], snap.radii.size,
         snap.box_lo.tolist(), snap.box_hi.tolist())
log.info("grid %s cells, voxel_size %s m, origin %s m, spacing %s, anchor %s, seam %s, "
         "slip %s m", grid.shape, list(grid.voxel_size), list(grid.origin),
         cfg["spacing"], anchor, list(grid.seam), list(grid.slip))
t0 = time.perf_counter()
solid = voxelize(snap.positions, snap.radii, grid)
por = 1.0 - solid.mean()
log.info("rule I: porosity %.6f (DEM snapshot: %s) in %.2f s", por,
         snap.attrs.get("porosity", "n/a"), time.perf_counter() - t0)
write_solid(
    sm.output[0], solid, grid, snap, cfg["grid_n"],
    provenance(case=sm.wildcards.case, wildcards=dict(sm.wildcards.items()), config=cfg),
    anchor=anchor, spacing=cfg["spacing"],
)
log.info("wrote %s", sm.output[0])
for xdmf in write_stage_viewables(sm.config, "pore", sm.output):
    log.info("ParaView: %s", xdmf)
