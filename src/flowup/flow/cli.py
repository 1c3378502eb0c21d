"""``flowup permeability IMAGE``: conductivity tensor of a 3D binary voxel image.

Inflow mode (default) runs the workflow's chain on the image taken as the sample: trim,
pad on the inlet side, keep fluid connected to the inlet (each can be turned off), one
MAC Stokes solve per axis, then the paper's upscaling (inset, bisection, Darcy's law).
Periodic mode uses the solver's periodic homogenization on the image as is.

``K`` is reported in length^2 of ``--voxel-size`` units per viscosity unit (default
``--voxel-size 1`` = voxel units, ``--viscosity 1``), i.e. ``K = kappa / mu``.

Sphere input (``--grid N``): SPHERES is a CSV with header ``x,y,z,r`` or a flowup DEM
snapshot ``.h5``; the box (``--box``, default the snapshot's) gets ``N`` isotropic cells
along its longest edge (:func:`flowup.pore.voxel_grid`), the rule-I grid is the solid;
``--boundary subvoxel`` puts the no-slip wall on the exact sphere surfaces
(:mod:`flowup.flow.subvoxel`), ``--boundary cutcell`` also takes the pressure cells and
the face apertures of the continuity equation from the spheres
(:mod:`flowup.flow.cutcell`). ``K`` is then in the input's length unit squared per
viscosity unit. Periodic mode wraps spheres crossing a face around.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import numpy as np

from flowup.flow.memory import peak_rss_mb
from flowup.imaging import (
    FORMATS,
    ImageError,
    SphereInput,
    parse_shape,
    read_image,
    read_spheres,
)
from flowup.pore.geometry import AXIS_NAMES, PoreGeometryError, pore_geometry
from flowup.upscale.darcy import SolveFields, UpscaleError, upscale


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="flowup permeability",
        description="Permeability (conductivity K = kappa/mu) tensor of a 3D binary voxel "
        "image; nonzero voxels are solid. Formats: " + ", ".join(FORMATS) + " (flowup's "
        "solid_*.h5 voxel artifacts).",
    )
    p.add_argument("image", help="image file (.npy, .raw with --shape, .tif/.tiff, .h5), "
                   "or with --grid a sphere file (CSV x,y,z,r or DEM snapshot .h5)")
    p.add_argument("--mode", choices=("inflow", "periodic"), default="inflow",
                   help="inflow-driven solves + paper upscaling (default), or periodic "
                   "homogenization")
    p.add_argument("--axis", choices=("x", "y", "z", "all"), default="all",
                   help="flow direction(s) (default: all three -> full tensor)")
    p.add_argument("--voxel-size", type=float, default=1.0, metavar="H",
                   help="voxel edge; K is in units of H^2 / viscosity (default 1: voxels)")
    p.add_argument("--viscosity", type=float, default=1.0, metavar="MU",
                   help="fluid viscosity (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    sph = p.add_argument_group("sphere input (SPHERES --grid N)")
    sph.add_argument("--grid", type=int, metavar="N",
                     help="the input is spheres: N cells along the longest box edge")
    sph.add_argument("--box", metavar="X0,Y0,Z0,X1,Y1,Z1",
                     help="box of the spheres (required for CSV; default: the snapshot's)")
    sph.add_argument("--boundary", choices=("staircase", "subvoxel", "cutcell"),
                     default="staircase",
                     help="no-slip on the rule-I voxel faces (staircase, default) or on "
                     "the exact sphere surfaces (subvoxel; cutcell: also cut-cell "
                     "continuity; sphere input only)")
    raw = p.add_argument_group(".raw images")
    raw.add_argument("--shape", metavar="NX,NY,NZ", help="array shape (required for .raw)")
    raw.add_argument("--dtype", default="uint8", help="voxel type (default uint8)")
    raw.add_argument("--order", choices=("C", "F"), default="C",
                     help="C: last index fastest (numpy tofile, default); F: first fastest")
    pre = p.add_argument_group("inflow pre-processing (paper §3, §5.1)")
    pre.add_argument("--trim", type=float, default=0.02, metavar="P1",
                     help="fraction of N trimmed from every face (default 0.02)")
    pre.add_argument("--pad", type=float, default=0.05, metavar="P2",
                     help="fluid layers before the inlet as a fraction of N (default 0.05)")
    pre.add_argument("--inset", type=float, default=0.09, metavar="P3",
                     help="inset of the sample box for the averages (default 0.09)")
    pre.add_argument("--no-trim", action="store_true", help="do not trim")
    pre.add_argument("--no-pad", action="store_true", help="do not pad the inlet")
    pre.add_argument("--no-connectivity", action="store_true",
                     help="keep fluid not connected to the inlet")
    pre.add_argument("--dead-ends", choices=("keep", "remove"), default="keep",
                     help="pockets connected to the inlet only (default keep)")
    sol = p.add_argument_group("solver")
    sol.add_argument("--tol", type=float, default=1e-8, help="relative residual (1e-8)")
    sol.add_argument("--mem-limit-mb", type=int, default=None,
                     help="fail early when the solver's memory estimate exceeds this")
    sol.add_argument("--quiet", action="store_true", help="no solver progress on stderr")
    return p


def _finite(x: Any) -> Any:
    """JSON has no NaN: None instead."""
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _solve_info(res: Any) -> dict[str, Any]:
    return {
        "iterations": int(getattr(res, "iterations", 0)),
        "residual": float(getattr(res, "residual", float("nan"))),
        "converged": bool(getattr(res, "converged", False)),
        "seconds": float(getattr(res, "seconds", float("nan"))),
    }


def run_inflow(solid: np.ndarray, args: argparse.Namespace, label: str,
               log: Any, surfaces: Any = None) -> dict[str, Any]:
    from flowup.flow import solve_stokes

    axes = range(3) if args.axis == "all" else [AXIS_NAMES.index(args.axis)]
    trim = 0.0 if args.no_trim else args.trim
    pad = 0.0 if args.no_pad else args.pad
    per_axis: dict[str, Any] = {}
    porosity: dict[str, float] = {}
    steps_by_axis: dict[str, dict[str, float]] = {}

    def solves():
        for a in axes:
            dom = pore_geometry(solid, a, trim, pad, dead_ends=args.dead_ends,
                                connectivity=not args.no_connectivity,
                                label=f"{label}, axis {AXIS_NAMES[a]}")
            porosity.update(image=dom.porosity["rule_I"], sample=dom.porosity["trimmed"])
            steps_by_axis[AXIS_NAMES[a]] = dict(dom.porosity)
            fluid, bopts = _boundary(dom.fluid, surfaces, dom, args.boundary)
            res = solve_stokes(fluid, a, voxel_size=args.voxel_size,
                               viscosity=args.viscosity, tol=args.tol,
                               mem_limit_mb=args.mem_limit_mb, log=log, **bopts)
            info = _solve_info(res)
            info.update(trim_cells=dom.trim_cells, pad_cells=dom.pad_cells,
                        domain_shape=list(dom.fluid.shape))
            per_axis[AXIS_NAMES[a]] = info
            yield SolveFields(np.asarray(res.pressure), tuple(res.velocity), fluid, a,
                              args.voxel_size, dom.pad_cells)

    up = upscale(solves(), inset=args.inset)
    return {
        "K": up.K.tolist(),
        "K_diag": up.K_diag.tolist(),
        "porosity": porosity["sample"],
        "porosity_image": porosity["image"],
        "porosity_steps": steps_by_axis,
        "inset_box": [[s.start, s.stop] for s in up.inset_box],
        "directions": per_axis,
    }


def _boundary(fluid: np.ndarray, surfaces: Any, dom: Any, boundary: str
              ) -> tuple[np.ndarray, dict[str, Any]]:
    """Fluid mask and solver options of a boundary: the surface of ``dom`` (subvoxel,
    cutcell), and for cutcell its fractions and pressure mask."""
    from flowup.flow.cutcell import boundary_options

    if surfaces is None:
        return fluid, {}
    return boundary_options(boundary, fluid, surfaces(dom))


def run_periodic(solid: np.ndarray, args: argparse.Namespace, label: str,
                 log: Any, surfaces: Any = None) -> dict[str, Any]:
    from flowup.flow import conductivity_column, permeability_periodic, solve_periodic

    fluid = ~solid
    if not fluid.any():
        raise PoreGeometryError(f"{label}: the image has no fluid voxel (all solid)")
    fluid, bopts = _boundary(fluid, surfaces, None, getattr(args, "boundary", "staircase"))
    opts = dict(voxel_size=args.voxel_size, viscosity=args.viscosity, tol=args.tol,
                mem_limit_mb=args.mem_limit_mb, log=log, **bopts)
    per_axis = {}
    if args.axis == "all":
        K, results = permeability_periodic(fluid, **opts)
        K = np.asarray(K, dtype=float)
        for j, res in enumerate(results):
            per_axis[AXIS_NAMES[j]] = _solve_info(res)
        diag = np.diag(K).copy()
    else:
        # one body-force solve gives one column of K: K[i, j] = <u_i> / f
        j = AXIS_NAMES.index(args.axis)
        res = solve_periodic(fluid, j, **opts)
        K = np.full((3, 3), np.nan)
        K[:, j] = conductivity_column(res)
        per_axis[args.axis] = _solve_info(res)
        diag = np.full(3, np.nan)
        diag[j] = K[j, j]
    por = 1.0 - float(solid.mean())
    return {"K": K.tolist(), "K_diag": diag.tolist(), "porosity": por,
            "porosity_image": por, "directions": per_axis}


def parse_box(text: str) -> tuple[np.ndarray, np.ndarray]:
    """``X0,Y0,Z0,X1,Y1,Z1`` -> (lo, hi); ValueError unless six numbers with hi > lo."""
    try:
        v = [float(t) for t in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 6 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"--box {text!r}: need six numbers X0,Y0,Z0,X1,Y1,Z1")
    lo, hi = np.array(v[:3]), np.array(v[3:])
    if np.any(hi <= lo):
        raise ValueError(f"--box {text!r}: need X1 > X0, Y1 > Y0, Z1 > Z0")
    return lo, hi


def sphere_problem(spheres: SphereInput, args: argparse.Namespace
                   ) -> tuple[np.ndarray, Any, dict[str, Any]]:
    """Rule-I solid, surface factory and JSON extras of sphere input (``--grid N``).

    Sets ``args.voxel_size`` to the grid's voxel edge (K in the input's unit squared).
    The surface factory maps a :class:`~flowup.pore.geometry.FluidDomain` (inflow) or
    None (periodic) to the :class:`~flowup.flow.subvoxel.SphereSurface` of that domain,
    or is None for the staircase boundary.
    """
    from flowup.flow.subvoxel import domain_surface, sphere_fluid
    from flowup.pore.voxelize import voxel_grid, voxelize

    where = str(spheres.path)
    if args.grid < 2:
        raise ValueError(f"--grid must be at least 2, got {args.grid}")
    if args.box is not None:
        lo, hi = parse_box(args.box)
    elif spheres.box_lo is not None:
        lo, hi = spheres.box_lo, spheres.box_hi
    else:
        raise ValueError(f"{where}: CSV sphere input needs --box X0,Y0,Z0,X1,Y1,Z1")
    grid = voxel_grid(lo, hi, args.grid)
    h = grid.voxel_size[0]  # cubic cells (the default spacing)
    pos, rad = spheres.positions, spheres.radii
    periodic = args.mode == "periodic"
    if periodic:
        ext = hi - lo
        if np.any(np.abs(np.asarray(grid.shape) * h - ext) > 1e-6 * ext):
            raise ValueError(
                f"{where}: periodic mode needs box edges that are whole multiples of the "
                f"voxel size {h:g} (box {ext.tolist()}, grid {list(grid.shape)}); choose "
                "--grid or --box accordingly")
        # wrap the centres into the period (spheres crossing a face wrap around)
        pos = lo + np.mod(pos - lo, ext)
        origin = lo
        grid = type(grid)(shape=grid.shape, voxel_size=h, origin=tuple(float(o) for o in lo))
        solid = ~sphere_fluid((pos - origin) / h, rad / h, grid.shape, periodic=True)
    else:
        out = np.any((pos < lo - 1e-9 * (hi - lo)) | (pos > hi + 1e-9 * (hi - lo)), axis=1)
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise ValueError(
                f"{where}: {int(out.sum())} sphere centre(s) outside the box "
                f"{lo.tolist()} .. {hi.tolist()} (first: sphere {i} at {pos[i].tolist()})")
        solid = voxelize(pos, rad, grid)
    if solid.all():
        raise ValueError(f"{where}: no fluid cell on the {list(grid.shape)} grid")
    args.voxel_size = h
    surfaces = None
    if args.boundary in ("subvoxel", "cutcell"):
        def surfaces(dom: Any) -> Any:
            if dom is None:
                return domain_surface(pos, rad, grid.origin, h, grid.shape)
            corner = np.asarray(grid.origin) + dom.trim_cells * h
            corner[dom.axis] -= dom.pad_cells * h
            return domain_surface(pos, rad, corner, h, dom.fluid.shape, axis=dom.axis,
                                  pad_cells=dom.pad_cells)
    extra = {"input": "spheres", "n_spheres": int(rad.size), "grid": int(args.grid),
             "box": [lo.tolist(), hi.tolist()], "grid_origin": list(grid.origin)}
    return solid, surfaces, extra


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    t0 = time.perf_counter()

    def log(msg: Any, *rest: Any) -> None:
        if not args.quiet and not args.json:
            print(str(msg) % rest if rest else str(msg), file=sys.stderr)

    try:
        if args.voxel_size <= 0 or args.viscosity <= 0:
            raise ValueError("--voxel-size and --viscosity must be positive")
        for name in ("trim", "pad", "inset"):
            if getattr(args, name) < 0:
                raise ValueError(f"--{name} must be non-negative")
        runner = run_inflow if args.mode == "inflow" else run_periodic
        extra: dict[str, Any] = {}
        if args.grid is not None:
            spheres = read_spheres(args.image)
            solid, surfaces, extra = sphere_problem(spheres, args)
            label = str(spheres.path)
            out = runner(solid, args, label, log, surfaces)
            path, image_h = spheres.path, None
        else:
            if args.boundary != "staircase" or args.box is not None:
                raise ValueError("--boundary subvoxel/cutcell and --box need sphere input "
                                 "(SPHERES --grid N)")
            shape = parse_shape(args.shape) if args.shape else None
            img = read_image(args.image, shape=shape, dtype=args.dtype, order=args.order)
            if img.solid.all():
                raise ImageError(f"{img.path}: the image is all solid (no fluid voxel)")
            label = str(img.path)
            out = runner(img.solid, args, label, log)
            solid, path, image_h = img.solid, img.path, img.voxel_size
    except (ImageError, PoreGeometryError, UpscaleError, ValueError, MemoryError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    out.update(
        image=str(path),
        shape=list(solid.shape),
        mode=args.mode,
        voxel_size=args.voxel_size,
        viscosity=args.viscosity,
        image_voxel_size=image_h,
        boundary=args.boundary,
        **extra,
        seconds=time.perf_counter() - t0,
        peak_memory_mb=peak_rss_mb(),
    )
    if args.json:
        print(json.dumps(_finite(out), allow_nan=False))
        return 0
    print(f"{out['image']}: shape {tuple(out['shape'])}, mode {args.mode}, "
          f"porosity {out['porosity']:.6f}")
    print(f"K [voxel_size^2 / viscosity units] (voxel_size {args.voxel_size:g}, "
          f"viscosity {args.viscosity:g}):")
    for row in out["K"]:
        print("  " + "  ".join(f"{v: .6e}" for v in row))
    for name, d in out["directions"].items():
        print(f"  {name}: converged={d['converged']} residual={d['residual']:.2e} "
              f"iterations={d['iterations']} {d['seconds']:.2f} s")
    print(f"peak memory {out['peak_memory_mb']:.0f} MB, {out['seconds']:.1f} s")
    return 0
