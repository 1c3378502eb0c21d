"""Grid convergence of K on a periodic sphere packing, averaged over grid offsets.

The spheres of a DEM snapshot whose centres lie in a central cube (``--inset`` of the
shortest box edge removed on each side) are taken as one period of a 3-periodic medium:
the cube is the period and spheres crossing its faces wrap around (at the seams they may
overlap their new neighbours; the medium is still exactly defined by the spheres and the
period, so every boundary converges to the same K). Each ``N`` is solved with the cube
shifted against the grid by ``--offsets`` sub-voxel shifts (a 3D Kronecker sequence;
offset 0 is the unshifted grid), periodic body force along ``--axis``, for each
``flow.boundary``.

Why offsets: on a random packing the error at one ``N`` is a systematic part (the
discretisation's order) plus a part that depends on where the sphere surfaces fall
between the nodes, which changes erratically with ``N``. Averaging over shifts of the
same medium against the grid keeps the first and averages the second out, so an
observed order can be read off the means; the spread over the shifts is printed beside
them (it is itself a measure of the alignment error at that ``N``).

Printed per ``N`` and boundary: K per shift, mean, standard error of the mean,
iterations, CPU time and peak RSS; then the change of the mean from the coarsest ``N``,
the observed order of consecutive triples of means (Celik et al. 2008, labelled when the
differences oscillate), and the cost against staircase. Run by hand inside the
heavy-job lock::

    OMP_NUM_THREADS=1 flock /tmp/flowup-heavy.lock .venv/bin/python \\
        benchmarks/study_periodic_order.py results/A/dem/snap_01.h5 --sizes 100 125 150
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.dem.snapshot import read_snapshot  # noqa: E402
from flowup.flow import conductivity_column, solve_periodic  # noqa: E402
from flowup.flow.cutcell import boundary_options  # noqa: E402
from flowup.flow.geometries import grid_shifts  # noqa: E402
from flowup.flow.subvoxel import domain_surface, sphere_fluid  # noqa: E402
from flowup.upscale.richardson import convergence_trend, observed_order  # noqa: E402

AXES = {"x": 0, "y": 1, "z": 2}
BOUNDARIES = ("staircase", "subvoxel", "cutcell")

def periodic_cell(positions: np.ndarray, radii: np.ndarray, box_lo: np.ndarray,
                  box_hi: np.ndarray, inset: float) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray, float]:
    """Spheres with centres in the central cube of the box and the cube's corner, edge."""
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    edge = float(np.min(hi - lo)) * (1.0 - 2.0 * inset)
    corner = (lo + hi) / 2 - edge / 2
    keep = np.all((positions >= corner) & (positions < corner + edge), axis=1)
    return positions[keep], radii[keep], corner, edge


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("snapshot")
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 125, 150])
    ap.add_argument("--offsets", type=int, default=4, help="grid shifts per N (default 4)")
    ap.add_argument("--inset", type=float, default=0.02,
                    help="fraction of the shortest box edge left out on each side")
    ap.add_argument("--axis", choices=list(AXES), default="x")
    ap.add_argument("--boundaries", nargs="+", choices=BOUNDARIES,
                    default=["staircase", "cutcell"])
    ap.add_argument("--tol", type=float, default=1e-6)
    args = ap.parse_args(argv)
    snap = read_snapshot(args.snapshot)
    pos, rad, corner, edge = periodic_cell(np.asarray(snap.positions), np.asarray(snap.radii),
                                           snap.box_lo, snap.box_hi, args.inset)
    axis = AXES[args.axis]
    d_mean = 2 * float(np.mean(rad))
    print(f"{args.snapshot}: {rad.size} spheres in the periodic cube of edge {edge:.4g} m "
          f"(inset {args.inset}), mean diameter {d_mean:.4g} m, axis {args.axis}, "
          f"{args.offsets} grid shifts per N", flush=True)
    print(f"{'N':>4} {'vox/d':>6} {'boundary':>9} {'mean K':>12} {'s.e.':>7} "
          f"{'K per shift':<48} {'it':>9} {'CPU s':>7} {'peak MB':>8}", flush=True)
    shifts = grid_shifts(args.offsets)
    means: dict[str, list[tuple[float, float]]] = {b: [] for b in args.boundaries}
    cost: dict[tuple[int, str], tuple[float, float]] = {}
    for n in sorted(args.sizes):
        h = edge / n
        for boundary in args.boundaries:
            ks, its, cpu, mb = [], [], 0.0, 0.0
            for shift in shifts:
                # the cube shifted by -shift voxels against the grid, centres wrapped
                origin = corner - shift * h
                c = np.mod(pos - origin, edge) / h
                fluid = sphere_fluid(c, rad / h, (n, n, n), periodic=True)
                surface = None
                c0 = time.process_time()
                if boundary != "staircase":
                    surface = domain_surface(pos, rad, origin, h, (n, n, n))
                mask, opts = boundary_options(boundary, fluid, surface)
                res = solve_periodic(mask, axis, voxel_size=h, tol=args.tol, **opts)
                cpu += time.process_time() - c0
                if not res.converged:
                    raise RuntimeError(f"N = {n} {boundary} shift {shift}: not converged "
                                       f"({res.residual:.2e})")
                ks.append(float(conductivity_column(res)[axis]))
                its.append(res.iterations)
                mb = max(mb, res.peak_memory_mb)
                del res, surface, opts, mask
            k = np.asarray(ks)
            sem = float(k.std(ddof=1) / np.sqrt(k.size)) if k.size > 1 else float("nan")
            means[boundary].append((h, float(k.mean())))
            cost[(n, boundary)] = (cpu / len(shifts), mb)
            per = " ".join(f"{x:.4e}" for x in k[:4]) + (" ..." if k.size > 4 else "")
            print(f"{n:4d} {d_mean / h:6.2f} {boundary:>9} {k.mean():12.5e} "
                  f"{sem / k.mean():7.2%} {per:<48} {min(its):>4}-{max(its):<4} "
                  f"{cpu / len(shifts):7.1f} {mb:8.0f}", flush=True)
    sizes = sorted(args.sizes)
    print("\nchange of the mean K from the coarsest N:")
    for b, rows in means.items():
        line = ", ".join(f"N = {n}: {k / rows[0][1] - 1:+.2%}"
                         for n, (_, k) in zip(sizes[1:], rows[1:], strict=True))
        print(f"  {b}: {line}")
    if len(sizes) >= 3:
        print("observed order of the means, consecutive triples:")
        for i in range(len(sizes) - 2):
            parts = [f"  N = {sizes[i]}/{sizes[i + 1]}/{sizes[i + 2]}:"]
            for b, rows in means.items():
                (hc, kc), (hm, km), (hf, kf) = rows[i : i + 3]
                p = observed_order(kc, km, kf, hc / hm, hm / hf)
                kind = convergence_trend(kc, km, kf)
                parts.append(f"{b} p = {p:.2f} [{kind}]")
            print(" ".join(parts))
    if "staircase" in args.boundaries:
        print("cost against staircase (CPU per solve, peak RSS):")
        for (n, b), (c, m) in cost.items():
            if b != "staircase":
                cs, ms = cost[(n, "staircase")]
                print(f"  N = {n}: {b} CPU x{c / cs:.2f}, RSS x{m / ms:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
