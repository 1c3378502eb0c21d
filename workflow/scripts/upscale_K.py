"""Rule upscale_K: Stokes solves of a snapshot -> conductivity tensor K (thin adapter).

Solves are read one at a time (only one in memory). A solve that did not converge is
upscaled all the same and flagged (``converged[axis] = false``, ``all_converged = false``).
"""

import logging

from flowup.flow.io import read_stokes
from flowup.io import provenance
from flowup.pore.io import read_fluid
from flowup.upscale import SolveFields
from flowup.upscale.hybge import upscale_with
from flowup.upscale.io import SolveInfo, write_conductivity
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.upscale)
grid_n = int(sm.params.pore["grid_n"])
info: dict[int, SolveInfo] = {}
meta: dict[str, float] = {}


def solves():
    for stokes_path, fluid_path in zip(sm.input.fields, sm.input.fluid, strict=True):
        dom = read_fluid(fluid_path)
        res = read_stokes(stokes_path)
        if res.axis != dom.axis or res.pressure.shape != dom.fluid.shape:
            raise ValueError(f"{stokes_path} (axis {res.axis}, {res.pressure.shape}) does not "
                             f"match {fluid_path} (axis {dom.axis}, {dom.fluid.shape})")
        level = logging.INFO if res.converged else logging.WARNING
        log.log(level, "%s: converged=%s residual=%.3e iterations=%d", stokes_path,
                res.converged, res.residual, res.iterations)
        info[dom.axis] = SolveInfo(
            converged=bool(res.converged), residual=float(res.residual),
            iterations=int(res.iterations), seconds=float(res.seconds),
            porosity_connected=dom.porosity.get("connected_sample", float("nan")),
        )
        meta.setdefault("porosity", dom.porosity["trimmed"])
        meta.setdefault("porosity_rule_I", dom.porosity.get("rule_I", float("nan")))
        meta.setdefault("viscosity", float(res.viscosity))
        if abs(meta["porosity"] - dom.porosity["trimmed"]) > 1e-12:
            raise ValueError(f"{fluid_path}: trimmed porosity differs between the axes")
        if float(res.viscosity) != meta["viscosity"]:
            raise ValueError(f"{stokes_path}: viscosity differs between the axes")
        # the solve's own cells too: flow.boundary cutcell has pressure (and flux) in
        # cut cells whose centre is solid; for the other boundaries res.fluid is a subset
        yield SolveFields(res.pressure, tuple(res.velocity), dom.fluid | res.fluid,
                          dom.axis, res.voxel_size, dom.pad_cells)


up = upscale_with(cfg["formula"], solves(), inset=cfg["inset"])
box_length = grid_n * max(up.voxel_size)  # longest edge of the grid (docs/upscale.md)
log.info("inset box %s of sample %s", [(s.start, s.stop) for s in up.inset_box],
         up.sample_shape)
log.info("conventions %s (upscale.formula %s)", sm.params.conventions, cfg["formula"])
log.info("K_diag [m^2/(Pa s)] = %s", up.K_diag.tolist())
log.info("K [m^2/(Pa s)] = %s", up.K.tolist())
log.info("porosity (trimmed sample, rule I) %.6f, box_length %.6g m", meta["porosity"],
         box_length)
if not all(s.converged for s in info.values()):
    log.warning("not all solves converged: %s",
                {a: s.converged for a, s in info.items()})
write_conductivity(
    sm.output[0], up, info, porosity=meta["porosity"], viscosity=meta["viscosity"],
    box_length=box_length, inset=cfg["inset"], snapshot=dict(sm.params.snapshot),
    porosity_rule_I=meta["porosity_rule_I"], formula=cfg["formula"],
    conventions=sm.params.conventions, boundary=sm.params.boundary,
    provenance_attrs=provenance(
        case=sm.wildcards.case, wildcards=dict(sm.wildcards.items()),
        config={"upscale": cfg, "pore": dict(sm.params.pore)},
    ),
)
log.info("wrote %s", sm.output[0])
