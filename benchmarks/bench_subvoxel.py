"""Staircase vs subvoxel vs cutcell no-slip on a DEM packing: K convergence and cost.

The snapshot is voxelized at each N (rule I, the workflow's trim / pad / connectivity)
and solved along one axis with each ``flow.boundary`` setting on the same domain box,
then upscaled as the workflow does (``cutcell``: its own pressure mask, the cells with
fluid fraction >= phi_min). Printed per N and boundary: K_ii, its change against the
previous N, iterations, wall and CPU time, peak RSS, and below it where the time went
(the sphere geometry: surface and cut-cell fractions; assembly, preconditioner set-up,
Krylov iterations) with the solver's peak RSS per phase; then the observed order of
consecutive grid triples and the time and memory ratios against staircase (same process,
same domain; under load the absolute times are upper bounds, the ratios are the figures),
and the kernel's peak RSS of the whole process (one size and boundary per process for a
configuration's exact peak).
Run by hand inside the heavy-job lock, e.g.::

    OMP_NUM_THREADS=1 flock /tmp/flowup-heavy.lock .venv/bin/python \\
        benchmarks/bench_subvoxel.py results/A/dem/snap_01.h5 --sizes 100 125 150
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.dem.snapshot import read_snapshot  # noqa: E402
from flowup.flow import solve_stokes  # noqa: E402
from flowup.flow.cutcell import (  # noqa: E402
    APERTURE_MIN,
    FACE_WEIGHTS,
    PHI_MIN,
    SAMPLES,
    SOLID_FACES,
    boundary_options,
)
from flowup.flow.mac import SURFACE_SCHEMES  # noqa: E402
from flowup.flow.memory import PeakRSS, peak_rss_mb  # noqa: E402
from flowup.flow.subvoxel import domain_surface  # noqa: E402
from flowup.pore import pore_geometry, voxel_grid, voxelize  # noqa: E402
from flowup.upscale import SolveFields, upscale  # noqa: E402
from flowup.upscale.richardson import convergence_trend, observed_order  # noqa: E402

AXES = {"x": 0, "y": 1, "z": 2}
BOUNDARIES = ("staircase", "subvoxel", "cutcell")


def _keep_phase_peaks(lines: list[str]):
    """A solver log that keeps only its per-phase peak RSS line."""
    def log(message: str) -> None:
        if message.startswith("peak RSS by phase"):
            lines.append(message)
    return log


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("snapshot")
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 125, 150])
    ap.add_argument("--axis", choices=list(AXES), default="x")
    ap.add_argument("--boundaries", nargs="+", choices=BOUNDARIES, default=list(BOUNDARIES),
                    help="boundaries to solve (default all; the ratios need staircase)")
    ap.add_argument("--sub-box", type=float, default=1.0, metavar="F",
                    help="solve the central sub-box of F times the snapshot box per edge "
                    "(finer resolutions of the same spheres at a smaller cost)")
    ap.add_argument("--samples", type=int, default=SAMPLES, help="cutcell sub-samples")
    ap.add_argument("--phi-min", type=float, default=PHI_MIN, help="cutcell phi_min")
    ap.add_argument("--aperture-min", type=float, default=APERTURE_MIN,
                    help="cutcell aperture_min")
    ap.add_argument("--surface-scheme", choices=["auto", *SURFACE_SCHEMES], default="auto",
                    help="sub-voxel walls in the viscous rows (default: Shortley-Weller "
                    "for cutcell, Gibou for subvoxel; flowup.flow.mac.SURFACE_SCHEMES)")
    ap.add_argument("--face-weights", choices=list(FACE_WEIGHTS), default="midpoint",
                    help="cutcell flux weights (flowup.flow.cutcell.FACE_WEIGHTS)")
    ap.add_argument("--solid-faces", choices=list(SOLID_FACES), default="closed",
                    help="cutcell faces whose centre lies in a sphere (closed, default; "
                    "wall: the earlier scheme; flowup.flow.cutcell.SOLID_FACES)")
    ap.add_argument("--keep-dead-ends", action="store_true",
                    help="keep the flux-free dead-end cells in the system (the solver "
                    "before 2026-12-22, 14:00 UTC; the default eliminates them exactly)")
    ap.add_argument("--mass", choices=["auto", "local", "identity"], default="auto",
                    help="short-wave term of the Schur approximation (default auto: "
                    "local with cut cells; identity: 0.5 I, the cut cells' term before "
                    "2026-12-24; flowup.flow.precond)")
    ap.add_argument("--mass-coef", type=float, default=None,
                    help="its coefficient c (default: flowup.flow.precond.MASS_COEF)")
    args = ap.parse_args(argv)
    precond = {"mass": args.mass, "mass_coef": args.mass_coef}
    snap = read_snapshot(args.snapshot)
    axis = AXES[args.axis]
    d_mean = 2 * float(np.mean(snap.radii))
    print(f"{args.snapshot}: {snap.radii.size} spheres, mean diameter {d_mean:.4g} m, "
          f"axis {args.axis}, surface scheme {args.surface_scheme}", flush=True)
    print(f"{'N':>4} {'vox/d':>6} {'boundary':>9} {'K_ii [m^2/(Pa s)]':>18} {'dK':>8} "
          f"{'it':>4} {'wall s':>7} {'CPU s':>7} {'peak MB':>8} {'+MB':>7}", flush=True)
    ks: dict[str, list[tuple[float, float]]] = {b: [] for b in args.boundaries}
    ratios = []
    for n in sorted(args.sizes):
        lo, hi = np.asarray(snap.box_lo, float), np.asarray(snap.box_hi, float)
        mid, half = (lo + hi) / 2, (hi - lo) / 2 * args.sub_box
        grid = voxel_grid(mid - half, mid + half, n)
        solid = voxelize(snap.positions, snap.radii, grid)
        dom = pore_geometry(solid, axis, trim_fraction=0.02, pad_fraction=0.05,
                            dead_ends="keep", grid_n=n)
        del solid
        h = grid.voxel_size
        h0 = float(np.prod(h)) ** (1 / 3)  # the edge (cubic cells by default)
        corner = np.asarray(grid.origin) + dom.trim_cells * np.asarray(h)
        corner[axis] -= dom.pad_cells * h[axis]
        cost = {}
        for boundary in args.boundaries:
            surface = None
            base = PeakRSS()._rss() / 2**20
            t0, c0 = time.perf_counter(), time.process_time()
            if boundary != "staircase":
                surface = domain_surface(snap.positions, snap.radii, corner, h,
                                         dom.fluid.shape, axis=axis,
                                         pad_cells=dom.pad_cells)
            cut_options = ({"samples": args.samples, "phi_min": args.phi_min,
                            "aperture_min": args.aperture_min,
                            "face_weights": args.face_weights,
                            "solid_faces": args.solid_faces}
                           if boundary == "cutcell" else {})
            fluid, opts = boundary_options(boundary, dom.fluid, surface, **cut_options)
            geometry_cpu = time.process_time() - c0
            if surface is not None:
                opts["surface_scheme"] = args.surface_scheme
            if args.keep_dead_ends:
                opts["eliminate_dead_ends"] = False
            opts.update(precond)
            phases: list[str] = []
            res = solve_stokes(fluid, axis, voxel_size=h, log=_keep_phase_peaks(phases),
                               **opts)
            secs, cpu = time.perf_counter() - t0, time.process_time() - c0
            if not res.converged:
                raise RuntimeError(f"N = {n} {boundary}: not converged ({res.residual:.2e})")
            up = upscale([SolveFields(res.pressure, tuple(res.velocity), fluid, axis,
                                      h, dom.pad_cells)])
            k = float(up.K_diag[axis])
            prev = ks[boundary][-1][1] if ks[boundary] else float("nan")
            ks[boundary].append((h0, k))
            cost[boundary] = (cpu, res.peak_memory_mb, res.peak_memory_mb - base)
            print(f"{n:4d} {d_mean / h0:6.2f} {boundary:>9} {k:18.6e} {k / prev - 1:+8.4f} "
                  f"{res.iterations:4d} {secs:7.1f} {cpu:7.1f} {res.peak_memory_mb:8.0f} "
                  f"{res.peak_memory_mb - base:7.0f}", flush=True)
            t = res.timings
            print(f"{'':>21} geometry {geometry_cpu:.1f} s CPU, assembly {t['assembly']:.1f} s, "
                  f"setup {t['setup']:.1f} s, Krylov {t['krylov']:.1f} s "
                  f"({t['krylov'] / max(res.iterations, 1):.2f} s per iteration), "
                  f"{res.n_unknowns} unknowns; {'; '.join(phases)}", flush=True)
            del res, up, surface, opts
        if "staircase" in cost:
            for b in cost:
                if b != "staircase":
                    ratios.append((n, b, cost[b][0] / cost["staircase"][0],
                                   cost[b][1] / cost["staircase"][1]))
    sizes = sorted(args.sizes)
    if len(sizes) >= 3:
        print("\nobserved order of consecutive triples (NaN: oscillating or flat):")
        for i in range(len(sizes) - 2):
            parts = [f"  N = {sizes[i]}/{sizes[i + 1]}/{sizes[i + 2]}:"]
            for b, rows in ks.items():
                if not rows:
                    continue
                (hc, kc), (hm, km), (hf, kf) = rows[i : i + 3]
                p = observed_order(kc, km, kf, hc / hm, hm / hf)
                kind = convergence_trend(kc, km, kf)
                parts.append(f"{b} p = {p:.3f} [{kind}] (K change {sizes[i]} -> "
                             f"{sizes[i + 2]}: {kf / kc - 1:+.4f})")
            print(" ".join(parts))
    if ratios:
        print("\nagainst staircase (same process, same domain; later boundaries run "
              "later, so their process peak bounds the memory they need):")
    for n, b, tr, mr in ratios:
        print(f"  N = {n}: {b} / staircase: CPU time x{tr:.3f}, process peak RSS x{mr:.3f}")
    # the kernel's high-water mark: exact, where the sampled phase peaks above can miss a
    # short spike (they move by up to ~100 MB between identical runs); it covers the whole
    # process, so it is one configuration's peak when one size and boundary ran
    print(f"\nprocess peak RSS (kernel, whole run): {peak_rss_mb():.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
