"""Benchmark of the MAC Stokes solver on random overlapping-sphere packings.

Every size is solved twice in the same process, on the same system: with the legacy
configuration (``flowup.flow.solver.LEGACY_OPTIONS``, the solver before issue 13) and with
the current defaults; the ``ratio`` line gives new / legacy for the wall and CPU time and
the peak memory, the permeability proxy ``K`` (superficial velocity over the mean pressure
gradient) of both and the largest relative difference of the two solutions (pressure and
velocity, against their max norms). Each solve runs in a forked child process, so that
its peak RSS is its own. ``--only new|legacy`` runs one of them.

Geometry: overlapping spheres (porosity 0.38, mean diameter 8.5 voxels, +-10 %), padded
with round(0.05 N) fluid layers on the inlet side and reduced to inlet-connected fluid
(:mod:`flowup.flow.geometries`, mimicking the pore stage). One solve along ``--axis``
per size; each line reports unknowns, assembly / preconditioner-setup / Krylov times,
iterations, wall and CPU time (the machine is shared: CPU time is the fairer figure when
others are busy), the true residual, the peak RSS during the solve, and the wall time and
wall time per unknown relative to the first (reference) size of the same run.

Run (shared machine: one thread, nice'd)::

    OMP_NUM_THREADS=1 nice .venv/bin/python benchmarks/bench_stokes.py            # 40 64 100
    OMP_NUM_THREADS=1 nice .venv/bin/python benchmarks/bench_stokes.py --big      # + 200
    OMP_NUM_THREADS=1 nice .venv/bin/python benchmarks/bench_stokes.py --sizes 64 --log

The load average (``os.getloadavg``) is printed before and after every solve: timings on
a loaded machine are upper bounds, the ratios in the same run are the fairer figures.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.flow import estimate_memory_bytes, solve_stokes  # noqa: E402
from flowup.flow import geometries as geo  # noqa: E402
from flowup.flow.memory import peak_rss_mb  # noqa: E402
from flowup.flow.solver import LEGACY_OPTIONS  # noqa: E402


def packing(n: int, seed: int, axis: int) -> np.ndarray:
    solid = geo.overlapping_spheres(n, porosity=0.38, mean_diameter=8.5, seed=seed)
    return geo.inflow_domain(solid, axis, max(1, round(0.05 * n)))


def _load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def _field_diff(a, b) -> float:
    """Largest relative difference of two solutions (pressure, velocity components)."""
    d = 0.0
    for fa, fb in zip(a, b, strict=True):
        fa, fb = np.nan_to_num(fa), np.nan_to_num(fb)
        d = max(d, np.abs(fa - fb).max() / max(np.abs(fb).max(), 1e-300))
    return float(d)


def _darcy_k(res) -> float:
    """Dimensionless permeability proxy: superficial mean velocity along the axis over the
    drop of the mean fluid pressure between the first and last cell layers."""
    ax = res.axis
    p = np.moveaxis(res.pressure, ax, 0)
    u = np.moveaxis(res.velocity[ax], ax, 0)
    dp = (np.nanmean(p[0]) - np.nanmean(p[-1])) / (p.shape[0] - 1)
    return float(0.5 * (u[1:] + u[:-1]).mean() / dp)


def _solve(fluid, axis, opts, log, conn) -> None:
    """One solve in a forked child process (so that each configuration's peak RSS is its
    own); sends back the figures and the solution."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = solve_stokes(fluid, axis, log=(lambda s: print("   ", s, flush=True))
                       if log else None, **opts)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    conn.send({"total": total, "cpu": cpu, "n": res.n_unknowns, "it": res.iterations,
               "timings": res.timings, "residual": res.residual, "peak": res.peak_memory_mb,
               "method": res.method, "converged": res.converged, "k": _darcy_k(res),
               "fields": (res.pressure, *res.velocity)})
    conn.close()


def _run(fluid, axis, opts, log) -> dict:
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_solve, args=(fluid, axis, opts, log, send))
    proc.start()
    send.close()
    out = recv.recv()
    proc.join()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[40, 64, 100])
    ap.add_argument("--big", action="store_true", help="also run N = 200")
    ap.add_argument("--axis", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--krylov", default=None, help="bicgstab | gmres")
    ap.add_argument("--only", choices=("new", "legacy"), default=None,
                    help="run one configuration only (default: both, legacy first)")
    ap.add_argument("--log", action="store_true", help="print the solver log")
    args = ap.parse_args(argv)
    sizes = list(args.sizes) + ([200] if args.big and 200 not in args.sizes else [])
    opts = {} if args.krylov is None else {"krylov": args.krylov}
    configs = [("legacy", {**LEGACY_OPTIONS, **opts}), ("new", opts)]
    if args.only:
        configs = [c for c in configs if c[0] == args.only]
    print(f"{'config':>6} {'N':>4} {'unknowns':>10} {'est.MB':>7} {'asm s':>6} {'setup s':>7} "
          f"{'it':>4} {'krylov s':>8} {'total s':>7} {'cpu s':>6} {'residual':>9} "
          f"{'peak MB':>7} {'t/ref':>6} {'(t/n)/ref':>9}  load before/after  method")
    ref = {}
    for n in sizes:
        fluid = packing(n, args.seed, args.axis)
        est = estimate_memory_bytes(fluid, args.axis) / 2**20
        done = {}
        for name, o in configs:
            load0 = _load()
            r = _run(fluid, args.axis, o, args.log)
            total, cpu = r["total"], r["cpu"]
            ref.setdefault(name, (total, r["n"]))
            tr = total / ref[name][0]
            tnr = (total / r["n"]) / (ref[name][0] / ref[name][1])
            tm = r["timings"]
            print(f"{name:>6} {n:4d} {r['n']:10d} {est:7.0f} "
                  f"{tm.get('assembly', 0):6.1f} {tm.get('setup', 0):7.1f} "
                  f"{r['it']:4d} {tm.get('krylov', 0):8.1f} {total:7.1f} {cpu:6.1f} "
                  f"{r['residual']:9.2e} {r['peak']:7.0f} {tr:6.2f} {tnr:9.2f}  "
                  f"{load0} {_load()}  {r['method']}"
                  f"{'' if r['converged'] else '  NOT CONVERGED'}", flush=True)
            done[name] = r
        if len(done) == 2:
            a, b = done["new"], done["legacy"]
            print(f" ratio {n:4d} new/legacy: wall {a['total'] / b['total']:.2f}, cpu "
                  f"{a['cpu'] / b['cpu']:.2f}, iterations {a['it']}/{b['it']}, peak MB "
                  f"{a['peak'] / b['peak']:.2f}; K {a['k']:.6e} / {b['k']:.6e} "
                  f"(rel. difference {abs(a['k'] / b['k'] - 1):.1e}); max rel. difference of "
                  f"the fields {_field_diff(a['fields'], b['fields']):.1e}", flush=True)
        del fluid, done
    print(f"parent process peak RSS (getrusage): {peak_rss_mb():.0f} MB (each solve runs in "
          f"a forked child); porosity target 0.38, 8.5 voxels per mean diameter, pad 5 %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
