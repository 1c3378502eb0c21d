"""Benchmark of the MAC Stokes solver on random overlapping-sphere packings.

Every size is solved three times in the same run, on the same geometry: with the legacy
configuration (``flowup.flow.solver.LEGACY_OPTIONS``, the solver before issue 13), with the
first issue-13 defaults (``PREVIOUS_OPTIONS``: symmetric V(1,1)/W(1,1) cycles) and with the
current defaults (``new``: cycles without pre-smoothing). The ``ratio`` lines give each
configuration against legacy and new against previous, for the wall and CPU time and the
peak memory, the permeability proxy ``K`` (superficial velocity over the mean pressure
gradient) of both and the largest relative difference of the two solutions (pressure and
velocity, against their max norms). Each solve runs in a forked child process that writes
its fields to a temporary file, so that its peak RSS is its own (the parent holds no
solution while a child runs). ``--only`` runs a subset.

``--fluid PATH`` solves a pore-stage flow domain (``fluid_{snap}_{axis}.h5``, e.g. the
paper-size domains of case A) along its own axis instead of the synthetic packings.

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
    OMP_NUM_THREADS=1 flock /tmp/flowup-heavy.lock .venv/bin/python \
        benchmarks/bench_stokes.py --fluid results/A/pore/fluid_01_x.h5        # paper size

The load average (``os.getloadavg``) is printed before and after every solve: timings on
a loaded machine are upper bounds, the ratios in the same run are the fairer figures.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flowup.flow import estimate_memory_bytes, solve_stokes  # noqa: E402
from flowup.flow import geometries as geo  # noqa: E402
from flowup.flow.memory import peak_rss_mb  # noqa: E402
from flowup.flow.solver import LEGACY_OPTIONS, PREVIOUS_OPTIONS  # noqa: E402

CONFIGS = {"legacy": LEGACY_OPTIONS, "previous": PREVIOUS_OPTIONS, "new": {}}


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


def _solve(fluid, axis, opts, log, tol, fields_path, conn) -> None:
    """One solve in a forked child process (so that each configuration's peak RSS is its
    own); sends back the figures and writes the solution to ``fields_path``."""
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = solve_stokes(fluid, axis, tol=tol, log=(lambda s: print("   ", s, flush=True))
                       if log else None, **opts)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    np.savez(fields_path, res.pressure, *res.velocity)
    conn.send({"total": total, "cpu": cpu, "n": res.n_unknowns, "it": res.iterations,
               "timings": res.timings, "residual": res.residual, "peak": res.peak_memory_mb,
               "method": res.method, "converged": res.converged, "k": _darcy_k(res),
               "fields": fields_path})
    conn.close()


def _fields(path: str) -> list[np.ndarray]:
    with np.load(path) as z:
        return [z[f"arr_{i}"] for i in range(4)]


def _ratio(n, a_name, a, b_name, b) -> str:
    return (f" ratio {n:4d} {a_name}/{b_name}: wall {a['total'] / b['total']:.2f}, cpu "
            f"{a['cpu'] / b['cpu']:.2f}, iterations {a['it']}/{b['it']}, peak MB "
            f"{a['peak'] / b['peak']:.2f}; K {a['k']:.9e} / {b['k']:.9e} (rel. difference "
            f"{abs(a['k'] / b['k'] - 1):.1e}); max rel. difference of the fields "
            f"{_field_diff(_fields(a['fields']), _fields(b['fields'])):.1e}")


def _run(fluid, axis, opts, log, tol, fields_path) -> dict:
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_solve, args=(fluid, axis, opts, log, tol, fields_path, send))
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
    ap.add_argument("--only", choices=tuple(CONFIGS), nargs="+", default=None,
                    help="run these configurations only (default: all, legacy first)")
    ap.add_argument("--fluid", default=None,
                    help="pore-stage fluid domain (fluid_*.h5) to solve instead of --sizes")
    ap.add_argument("--tol", type=float, default=1e-8, help="solver tolerance (1e-8)")
    ap.add_argument("--wall", default=None,
                    help="wall_treatment (default: the solver's; hybge-flow3d: reflect)")
    ap.add_argument("--log", action="store_true", help="print the solver log")
    args = ap.parse_args(argv)
    sizes = list(args.sizes) + ([200] if args.big and 200 not in args.sizes else [])
    opts = {} if args.krylov is None else {"krylov": args.krylov}
    if args.wall is not None:
        opts["wall_treatment"] = args.wall
    configs = [(name, {**o, **opts}) for name, o in CONFIGS.items()
               if not args.only or name in args.only]
    domains = []
    if args.fluid is not None:
        from flowup.pore.io import read_fluid

        dom = read_fluid(args.fluid)
        print(f"{args.fluid}: {'x'.join(map(str, dom.fluid.shape))} cells, axis {dom.axis}, "
              f"porosity {dom.fluid.mean():.3f}, pad {dom.pad_cells}, "
              f"attrs load_kpa={dom.attrs.get('load_kpa')}")
        domains.append((max(dom.fluid.shape), dom.axis, lambda d=dom: d.fluid))
    else:
        domains = [(n, args.axis, lambda n=n: packing(n, args.seed, args.axis)) for n in sizes]
    tmp = tempfile.mkdtemp(prefix="bench_stokes_")
    print(f"{'config':>8} {'N':>4} {'unknowns':>10} {'est.MB':>7} {'asm s':>6} {'setup s':>7} "
          f"{'it':>4} {'krylov s':>8} {'total s':>7} {'cpu s':>6} {'residual':>9} "
          f"{'peak MB':>7} {'t/ref':>6} {'(t/n)/ref':>9}  load before/after  method")
    ref = {}
    for n, axis, make in domains:
        fluid = make()
        est = estimate_memory_bytes(fluid, axis) / 2**20
        done = {}
        for name, o in configs:
            load0 = _load()
            r = _run(fluid, axis, o, args.log, args.tol, os.path.join(tmp, f"{name}_{n}.npz"))
            total, cpu = r["total"], r["cpu"]
            ref.setdefault(name, (total, r["n"]))
            tr = total / ref[name][0]
            tnr = (total / r["n"]) / (ref[name][0] / ref[name][1])
            tm = r["timings"]
            print(f"{name:>8} {n:4d} {r['n']:10d} {est:7.0f} "
                  f"{tm.get('assembly', 0):6.1f} {tm.get('setup', 0):7.1f} "
                  f"{r['it']:4d} {tm.get('krylov', 0):8.1f} {total:7.1f} {cpu:6.1f} "
                  f"{r['residual']:9.2e} {r['peak']:7.0f} {tr:6.2f} {tnr:9.2f}  "
                  f"{load0} {_load()}  {r['method']}"
                  f"{'' if r['converged'] else '  NOT CONVERGED'}", flush=True)
            done[name] = r
        pairs = [(a, "legacy") for a in ("previous", "new")] + [("new", "previous")]
        for a, b in pairs:
            if a in done and b in done:
                print(_ratio(n, a, done[a], b, done[b]), flush=True)
        for r in done.values():
            os.remove(r["fields"])
        del fluid, done
    os.rmdir(tmp)
    what = (args.fluid if args.fluid is not None else
            "porosity target 0.38, 8.5 voxels per mean diameter, pad 5 %")
    print(f"parent process peak RSS (getrusage): {peak_rss_mb():.0f} MB (each solve runs in "
          f"a forked child); {what}; options {opts or 'defaults'}, tol {args.tol:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
