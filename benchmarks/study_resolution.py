"""Resolution study of K on a real DEM snapshot: how K converges with the voxel size, and
what order the Richardson option should assume (docs/upscale.md, "Discretization error").

The snapshot is voxelized at each N (rule I, the workflow's trim / pad / connectivity),
solved along one axis and upscaled exactly as the workflow does. Printed: N, voxels per
mean diameter, trimmed porosity, K_ii [cm^2/(Pa s), paper units], its change against
the finest N, the observed order of each consecutive triple and the two-grid Richardson
estimates (order 1 and 2) of each consecutive pair, with their error against the finest
solve. Run by hand (it takes a few minutes)::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/study_resolution.py results/A/dem/snap_01.h5
    ... --sizes 32 48 64 96 128 --axis x
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.dem.snapshot import read_snapshot  # noqa: E402
from flowup.fit.units import PAPER_BOX_LENGTH, to_paper_units  # noqa: E402
from flowup.flow import solve_stokes  # noqa: E402
from flowup.pore import pore_geometry, voxel_grid, voxelize  # noqa: E402
from flowup.upscale import SolveFields, upscale  # noqa: E402
from flowup.upscale.richardson import observed_order, richardson  # noqa: E402

AXES = {"x": 0, "y": 1, "z": 2}


def k_at(snap, n: int, axis: int) -> tuple[float, float, float, int, float]:
    grid = voxel_grid(snap.box_lo, snap.box_hi, n)
    solid = voxelize(snap.positions, snap.radii, grid)
    dom = pore_geometry(solid, axis, trim_fraction=0.02, pad_fraction=0.05,
                        dead_ends="keep", grid_n=n)
    t0 = time.perf_counter()
    res = solve_stokes(dom.fluid, axis, voxel_size=grid.voxel_size)
    secs = time.perf_counter() - t0
    if not res.converged:
        raise RuntimeError(f"N = {n}: solve did not converge ({res.residual:.2e})")
    up = upscale([SolveFields(res.pressure, tuple(res.velocity), dom.fluid, axis,
                              grid.voxel_size, dom.pad_cells)])
    k = float(to_paper_units(up.K_diag[axis], PAPER_BOX_LENGTH, 1.0))
    return k, float(dom.porosity["trimmed"]), max(grid.voxel_size), res.iterations, secs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("snapshot")
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 48, 64, 96, 128])
    ap.add_argument("--axis", choices=list(AXES), default="x")
    args = ap.parse_args(argv)
    snap = read_snapshot(args.snapshot)
    axis = AXES[args.axis]
    d_mean = 2 * float(np.mean(snap.radii))
    rows = []
    print(f"{args.snapshot}: {snap.radii.size} spheres, mean diameter {d_mean:.4g} m, "
          f"axis {args.axis}")
    print(f"{'N':>4} {'vox/d':>6} {'porosity':>9} {'K_ii paper':>12} {'it':>3} {'s':>6}")
    for n in sorted(args.sizes):
        k, por, h, its, secs = k_at(snap, n, axis)
        rows.append((n, h, por, k))
        print(f"{n:4d} {d_mean / h:6.2f} {por:9.5f} {k:12.5e} {its:3d} {secs:6.1f}", flush=True)
    n_f, h_f, _, k_f = rows[-1]
    print(f"\nchange against N = {n_f}:")
    for n, _h, _p, k in rows[:-1]:
        print(f"  N = {n:4d}: K/K_finest - 1 = {k / k_f - 1:+.4f}")
    print("\nobserved order of consecutive triples (NaN: oscillating or flat):")
    triples = zip(rows, rows[1:], rows[2:], strict=False)
    for (nc, hc, _, kc), (nm, hm, _, km), (nf, hf, _, kf) in triples:
        p = observed_order(kc, km, kf, hc / hm, hm / hf)
        print(f"  N = {nc}/{nm}/{nf}: p = {p:.3f}")
    print(f"\ntwo-grid Richardson of consecutive pairs (error against N = {n_f}):")
    for (nc, hc, _, kc), (nf, hf, _, kf) in zip(rows, rows[1:], strict=False):
        parts = [f"  N = {nc}->{nf}: fine {kf / k_f - 1:+.4f}"]
        for p in (1.0, 2.0):
            est = richardson(kc, kf, hc / hf, p)
            parts.append(f"p={p:g}: extrapolated {float(est.extrapolated) / k_f - 1:+.4f}, "
                         f"GCI {float(est.gci_fine):.4f}")
        print("; ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
