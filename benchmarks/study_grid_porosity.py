"""Trimmed porosity against load for each grid placement, with the exact trimmed porosity
(docs/pore.md, "Porosity jumps"; issue 11).

For every snapshot ``snap_NN.h5`` (NN >= 01) of a DEM directory: the rule-I grid with
``anchor="centre"`` and ``anchor="walls"`` (cubic cells) and with ``spacing="per-axis"``,
its whole-grid and trimmed porosity, and the
*exact* porosity of the physical trim box ``[box_lo + t h, box_hi - t h]`` (for per-axis
cells ``t h_d`` per axis; rule I on a
``--fine`` times finer grid over that box, boundary cells weighted by their overlap with
it). ``--solve`` adds the three Stokes solves and the upscaled K_ii of each placement
(quick sizes only: ~2 s CPU per snapshot and placement at N = 48). Run by hand::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/study_grid_porosity.py results/B2/dem
    ... --grid-n 48 --fine 8 --solve
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.dem.snapshot import Snapshot, read_snapshot  # noqa: E402
from flowup.flow import solve_stokes  # noqa: E402
from flowup.pore import VoxelGrid, layer_cells, pore_geometry, voxel_grid, voxelize  # noqa: E402
from flowup.upscale import SolveFields, upscale  # noqa: E402


def exact_trimmed_porosity(snap: Snapshot, h, t: int, fine: int) -> float:
    """Fluid fraction of ``[box_lo + t h, box_hi - t h]`` by rule I on an ``h/fine`` grid
    (``h`` one edge or one per axis)."""
    h = np.broadcast_to(np.asarray(h, dtype=float), (3,))
    a, b = snap.box_lo + t * h, snap.box_hi - t * h
    hf = float(h.min()) / fine
    shape = tuple(int(np.ceil((b[d] - a[d]) / hf)) + 2 for d in range(3))
    origin = tuple(0.5 * (a[d] + b[d]) - 0.5 * shape[d] * hf for d in range(3))
    grid = VoxelGrid(shape=shape, voxel_size=hf, origin=origin)  # type: ignore[arg-type]
    fluid = ~voxelize(snap.positions, snap.radii, grid)
    w = []
    for d in range(3):
        c = grid.cell_centres(d)
        w.append(np.clip(np.minimum(c + hf / 2, b[d]) - np.maximum(c - hf / 2, a[d]), 0, None))
    total = sum(w[0][i] * (w[1] @ fluid[i].astype(float) @ w[2]) for i in range(shape[0]))
    return float(total / (w[0].sum() * w[1].sum() * w[2].sum()))


def k_diag(solid: np.ndarray, h: float, args: argparse.Namespace) -> np.ndarray:
    fields = []
    for axis in range(3):
        dom = pore_geometry(solid, axis, args.trim, args.pad, grid_n=args.grid_n)
        res = solve_stokes(dom.fluid, axis, voxel_size=h, tol=1e-8)
        fields.append(SolveFields(res.pressure, tuple(res.velocity), dom.fluid, axis, h,
                                  dom.pad_cells))
    return np.asarray(upscale(fields, inset=0.09).K_diag)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dem_dir", type=Path, help="directory with snap_NN.h5")
    ap.add_argument("--grid-n", type=int, default=48)
    ap.add_argument("--trim", type=float, default=0.02)
    ap.add_argument("--pad", type=float, default=0.05)
    ap.add_argument("--fine", type=int, default=8, help="refinement of the exact porosity")
    ap.add_argument("--solve", action="store_true", help="also K_ii of each placement")
    args = ap.parse_args(argv)
    paths = sorted(p for p in args.dem_dir.glob("snap_??.h5") if p.stem != "snap_00")
    if not paths:
        print(f"no snap_NN.h5 in {args.dem_dir}", file=sys.stderr)
        return 1
    t = layer_cells(args.trim, args.grid_n)
    print("snap load  L_z/h  slip/h | DEM    | whole: centre walls per-axis | trimmed: centre "
          "walls exact per-axis exact" + (" | K_ii centre ; walls ; per-axis [m^2/(Pa s)]"
                                         if args.solve else ""))
    for path in paths:
        snap = read_snapshot(path)
        row, ks = {}, []
        for anchor in ("centre", "walls", "per-axis"):
            spacing = "per-axis" if anchor == "per-axis" else "cubic"
            grid = voxel_grid(snap.box_lo, snap.box_hi, args.grid_n,
                              anchor="centre" if anchor == "per-axis" else anchor,
                              spacing=spacing)
            solid = voxelize(snap.positions, snap.radii, grid)
            dom = pore_geometry(solid, 2, args.trim, args.pad, grid_n=args.grid_n,
                                connectivity=False)
            row[anchor] = (dom.porosity["rule_I"], dom.porosity["trimmed"], grid)
            if args.solve:
                ks.append(np.array2string(k_diag(solid, grid.voxel_size, args), precision=4))
        grid = row["walls"][2]
        h = grid.voxel_size[0]
        exact = exact_trimmed_porosity(snap, h, t, args.fine)
        exact_pa = exact_trimmed_porosity(snap, row["per-axis"][2].voxel_size, t, args.fine)
        load = snap.load_kpa
        print(f"{path.stem[5:]:>4} {load:5.0f}{snap.attrs.get('branch', '')} "
              f"{(snap.box_hi[2] - snap.box_lo[2]) / h:6.2f} {grid.slip[2] / h:+6.2f} | "
              f"{snap.porosity:.4f} | "
              f"{row['centre'][0]:.4f} {row['walls'][0]:.4f} {row['per-axis'][0]:.4f} | "
              f"{row['centre'][1]:.4f} {row['walls'][1]:.4f} {exact:.4f} "
              f"{row['per-axis'][1]:.4f} {exact_pa:.4f}"
              + (f" | {ks[0]} ; {ks[1]} ; {ks[2]}" if args.solve else ""), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
