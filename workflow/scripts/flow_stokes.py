"""Rule flow_stokes: flow domain of one axis -> one MAC Stokes solve (thin adapter).

Writes the full solution to ``output.fields`` (a temp() file of the workflow: the
upscaling reads it, Snakemake deletes it afterwards unless ``flow.keep_fields`` names the
snapshot) and its small permanent summary to ``output.summary`` (docs/artifacts.md).

A solve that does not converge is still written (``converged = false`` and its residual)
and flagged in the log; the upscaling carries the flag on. With ``flow.boundary:
subvoxel`` (or ``cutcell``) the DEM snapshot (a declared input) gives the sphere surfaces;
``cutcell`` solves on its own pressure mask (cells with a fluid fraction >= phi_min).
"""

import logging

from flowup.dem.snapshot import read_snapshot
from flowup.flow import solve_stokes
from flowup.flow.cutcell import boundary_options
from flowup.flow.io import write_stokes, write_stokes_summary
from flowup.flow.subvoxel import domain_surface
from flowup.flow.summary import summarize
from flowup.io import provenance
from flowup.pore.io import read_fluid
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.flow)
dom = read_fluid(sm.input.fluid)
surface = None
if cfg["boundary"] != "staircase":
    snap = read_snapshot(sm.input.snapshot)
    surface = domain_surface(snap.positions, snap.radii, dom.origin, dom.voxel_size,
                             dom.fluid.shape, axis=dom.axis, pad_cells=dom.pad_cells)
    log.info("%s boundary: %d spheres of %s", cfg["boundary"], snap.radii.size,
             sm.input.snapshot)
fluid, boundary_opts = boundary_options(cfg["boundary"], dom.fluid, surface)
if "cut" in boundary_opts:
    log.info("cut cells: fluid fraction %.6f (sampled), %d pressure cells (rule I: %d)",
             float(boundary_opts["cut"].volume.mean()), int(fluid.sum()),
             int(dom.fluid.sum()))
# fail-early threshold of the solver (its own estimate); resources.mem_mb is only the
# scheduler's reservation, from a cruder model
mem_limit = int(cfg["mem_limit_mb"])
log.info("%s: domain %s, axis %s, voxel_size %s m, porosity (connected) %.6f, "
         "mem limit %d MB", sm.input.fluid, dom.fluid.shape, sm.wildcards.axis,
         list(dom.voxel_size), dom.porosity.get("connected", float("nan")), mem_limit)
result = solve_stokes(
    fluid, dom.axis, voxel_size=dom.voxel_size, viscosity=cfg["viscosity"],
    inflow_velocity=cfg["inflow_velocity"], tol=cfg["tolerance"],
    mem_limit_mb=mem_limit, log=log.info, wall_treatment=cfg["wall"], **boundary_opts,
)
level = logging.INFO if result.converged else logging.WARNING
log.log(level, "converged=%s residual=%.3e iterations=%d in %.1f s (%s, %d unknowns)",
        result.converged, result.residual, result.iterations, result.seconds,
        result.method, result.n_unknowns)
extra = {k: dom.attrs[k] for k in ("load_kpa", "branch", "removal_set", "grid_n")
         if k in dom.attrs}
# corner of the domain in the DEM frame (m), so the ParaView sidecar overlays the
# rule-I grid and the particles
extra.update(origin=[float(v) for v in dom.origin], pad_cells=dom.pad_cells,
             wall=cfg["wall"], cleanup=dom.attrs.get("cleanup", "none"),
             trim_cells=dom.trim_cells,
             porosity_trimmed=dom.porosity.get("trimmed", float("nan")),
             porosity_connected=dom.porosity.get("connected_sample", float("nan")),
             boundary=cfg["boundary"])
prov = provenance(case=sm.wildcards.case, wildcards=dict(sm.wildcards.items()), config=cfg)
write_stokes(result, sm.output.fields, provenance_attrs=prov, extra_attrs=extra)
log.info("wrote %s", sm.output.fields)
write_stokes_summary(summarize(result), result, sm.output.summary, provenance_attrs=prov,
                     extra_attrs=extra)
log.info("wrote %s", sm.output.summary)
