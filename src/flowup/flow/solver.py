"""Public Stokes solves: inflow-driven (paper eq. 16) and periodic homogenisation cells.

See :mod:`flowup.flow.mac` for the grid and discretisation conventions and
``docs/flow.md`` for the solver design, the wall treatment study and the benchmarks.
"""

from __future__ import annotations

import os
import resource
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

try:  # the in-place kernels behind scipy's CSR/CSC products (see fused_matvec)
    from scipy.sparse import _sparsetools
except ImportError:  # pragma: no cover
    _sparsetools = None

from flowup.flow import krylov, mac
from flowup.flow.precond import PRECOND_DEFAULTS, BlockPreconditioner

Log = Callable[[str], object] | None

#: solver options accepted as ``**solver_options`` (besides the keys of PRECOND_DEFAULTS)
SOLVER_DEFAULTS: dict = {
    "krylov": "bicgstab",  # "bicgstab" (short recurrence, least memory) or "gmres"
    "maxiter": 400,  # preconditioned iterations of the first attempt
    "restart": 30,  # GMRES restart length
    "gmres_basis_float32": True,  # float32 Arnoldi basis (restarts refine in float64)
    "fallback": True,  # retry with stronger settings, then a direct solve
    "fallback_maxiter": None,  # iterations of the retry (None: max(2 maxiter, 200))
    "direct_max_unknowns": 150_000,  # SuperLU only up to this size
    "large_unknowns": 2_000_000,  # above: memory-lean retry (float32, GMRES(20))
    "wall_treatment": "corner_zero",  # tangential no-slip at staircase walls (docs/flow.md)
    "surface": None,  # flow.subvoxel.SphereSurface: sub-voxel no-slip (flow.boundary)
    "log_every": 10,  # log the Krylov residual every this many iterations
    "fused_matvec": True,  # saddle-point product without temporaries (False: MacSystem's)
}

#: solver options that reproduce the configuration before issue 13 (for benchmarks and
#: the equivalence test): no coarse-operator filtering in the velocity AMG, P stored in
#: CSR beside R, unfused matrix-vector product
LEGACY_OPTIONS: dict = {
    "fused_matvec": False,
    "velocity_amg": {"method": "sa"},
    "store_prolongation": True,
}

#: bytes per unknown and per grid cell for :func:`estimate_memory_bytes` (measured on
#: the benchmark packings with the default options, see docs/flow.md; conservative)
_BYTES_PER_UNKNOWN = 280.0
_BYTES_PER_CELL = 50.0


class StokesMemoryError(MemoryError):
    """The estimated memory of a solve exceeds the allowed limit."""


@dataclass(frozen=True)
class StokesResult:
    """Solution of one MAC Stokes solve, in SI units.

    Conventions: cell ``(i, j, k)`` spans ``[i h, (i+1) h] x ...``; component ``d`` of the
    velocity is stored on the faces normal to ``d``, face ``m`` along ``d`` (at coordinate
    ``m h``) separating cell ``m-1`` from cell ``m``, so cell ``i`` owns faces ``i`` (low)
    and ``i+1`` (high). Inflow mode: the inlet is face 0 along ``axis`` (carrying the
    Dirichlet profile), the outlet the last face ``n_axis``. Periodic mode: face ``n_d`` is
    a copy of face 0.

    Attributes
    ----------
    pressure : numpy.ndarray, shape (nx, ny, nz)
        Cell-centre pressure [Pa]; NaN in solid cells and in fluid cells that carry no
        unknowns (not connected to the outlet). Inflow mode: the traction-free outlet
        fixes the level (p ~ 0 near the outlet). Periodic mode: the periodic part of the
        pressure, mean zero over each connected fluid component.
    velocity : tuple of 3 numpy.ndarray
        Staggered velocity [m/s], shapes (nx+1, ny, nz), (nx, ny+1, nz), (nx, ny, nz+1);
        zero on faces that are not unknowns (walls, solid).
    fluid : numpy.ndarray of bool
        Cells that carried unknowns.
    axis : int
        Flow direction (inflow mode) or body-force direction (periodic mode).
    periodic : bool
        True for a periodic homogenisation cell.
    driving : float
        Peak inflow velocity [m/s] (inflow mode) or body force [Pa/m] (periodic mode).
    voxel_size : tuple of 3 float
        Cell edges ``(h_x, h_y, h_z)`` [m] (equal for cubic voxels).
    viscosity : float
        Dynamic viscosity [Pa s].
    iterations : int
        Krylov iterations over all attempts.
    residual : float
        True relative residual ``||b - K x|| / ||b||`` of the dimensionless system.
    converged : bool
        ``residual <= tol``.
    seconds : float
        Wall time of assembly, setup and solve.
    residual_history : numpy.ndarray
        Relative residual per iteration (recurrence estimates; true values at checks).
    method : str
        What produced the returned solution.
    n_unknowns : int
        Velocity plus pressure unknowns.
    peak_memory_mb : float
        Peak resident memory of the process during the solve [MB] (NaN if unmeasured).
    setup_seconds : float
        Preconditioner setup time [s].
    attempts : tuple of str
        One line per attempt (method, iterations, residual).
    timings : dict
        Wall times [s]: ``assembly``, ``setup`` (preconditioner), ``krylov`` (iterations
        of all attempts), ``direct`` (SuperLU fallback, if run).
    """

    pressure: np.ndarray
    velocity: tuple[np.ndarray, np.ndarray, np.ndarray]
    fluid: np.ndarray
    axis: int
    periodic: bool
    driving: float
    voxel_size: tuple[float, float, float]
    viscosity: float
    iterations: int
    residual: float
    converged: bool
    seconds: float
    residual_history: np.ndarray
    method: str
    n_unknowns: int
    peak_memory_mb: float = float("nan")
    setup_seconds: float = 0.0
    attempts: tuple[str, ...] = field(default_factory=tuple)
    timings: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- helpers


class _PeakRSS:
    """Samples the resident set size of this process in a background thread."""

    def __init__(self, interval: float = 0.05):
        self.interval = interval
        self.peak = 0
        self.phase = "start"
        self.phase_peak: dict[str, float] = {}
        self._stop = threading.Event()
        self._page = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
        self._thread: threading.Thread | None = None

    def _rss(self) -> int:
        try:
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * self._page
        except (OSError, ValueError, IndexError):
            return 0

    def _sample(self) -> None:
        rss = self._rss()
        self.peak = max(self.peak, rss)
        mb = rss / 2**20
        if mb > self.phase_peak.get(self.phase, 0.0):
            self.phase_peak[self.phase] = mb

    def _run(self) -> None:
        while not self._stop.is_set():
            self._sample()
            self._stop.wait(self.interval)

    def mark(self, phase: str) -> None:
        """Start attributing samples to ``phase``."""
        self._sample()
        self.phase = phase
        self._sample()

    def summary(self) -> str:
        return ", ".join(f"{k} {v:.0f} MB" for k, v in self.phase_peak.items())

    def __enter__(self) -> _PeakRSS:
        self.peak = self._rss()
        if self.peak:
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.peak = max(self.peak, self._rss())

    @property
    def mb(self) -> float:
        return self.peak / 2**20 if self.peak else float("nan")


def count_unknowns(fluid: np.ndarray, axis: int | None = 0) -> int:
    """Upper bound of the number of unknowns (velocity + pressure) for ``fluid``.

    Counts fluid cells and faces between two fluid cells (plus outlet faces, or the
    wrap-around faces in periodic mode ``axis=None``) without connectivity analysis.
    """
    f = np.asarray(fluid, dtype=bool)
    n = int(f.sum())
    for d in range(3):
        a = np.moveaxis(f, d, 0)
        n += int((a[1:] & a[:-1]).sum())
        if axis is None:
            n += int((a[0] & a[-1]).sum())
        elif d == axis:
            n += int(a[-1].sum())
    return n


def estimate_memory_bytes(fluid: np.ndarray | None = None, axis: int | None = 0, *,
                          n_unknowns: int | None = None, n_cells: int | None = None) -> int:
    """Estimated peak memory [bytes] of :func:`solve_stokes` with the default options.

    Either pass ``fluid`` (and ``axis``, None for periodic) or the counts directly.
    The constants are calibrated on the benchmark packings (docs/flow.md; ~10 % above the
    measured peak at 12M unknowns) and cover assembly temporaries, the AMG hierarchies and
    the Krylov vectors of the first attempt, on top of the interpreter's own ~150 MB. The
    memory-lean retry of large systems needs up to ~30 % more.
    """
    if n_unknowns is None or n_cells is None:
        if fluid is None:
            raise ValueError("pass fluid or both n_unknowns and n_cells")
        n_unknowns = count_unknowns(fluid, axis) if n_unknowns is None else n_unknowns
        n_cells = int(np.asarray(fluid).size) if n_cells is None else n_cells
    return int(_BYTES_PER_UNKNOWN * n_unknowns + _BYTES_PER_CELL * n_cells)


def _check_memory(fluid: np.ndarray, axis: int | None, mem_limit_mb: float | None,
                  log: Log) -> None:
    if mem_limit_mb is None:
        return
    n = count_unknowns(fluid, axis)
    est = estimate_memory_bytes(n_unknowns=n, n_cells=int(fluid.size))
    if log is not None:
        log(f"memory estimate {est / 2**20:.0f} MB for {n} unknowns "
            f"(limit {mem_limit_mb:.0f} MB)")
    if est > mem_limit_mb * 2**20:
        raise StokesMemoryError(
            f"Stokes solve on a {'x'.join(map(str, fluid.shape))} grid with ~{n} unknowns "
            f"needs an estimated {est / 2**20:.0f} MB, more than mem_limit_mb="
            f"{mem_limit_mb:.0f} MB"
        )


def _split_options(solver_options: dict) -> tuple[dict, dict]:
    opts = dict(SOLVER_DEFAULTS)
    pre = dict(solver_options.pop("precond", {}) or {})
    for k in list(solver_options):
        if k in PRECOND_DEFAULTS:
            pre[k] = solver_options.pop(k)
    unknown = set(solver_options) - set(SOLVER_DEFAULTS)
    if unknown:
        raise TypeError(
            f"unknown solver option(s) {sorted(unknown)}; known: "
            f"{sorted(SOLVER_DEFAULTS) + sorted(PRECOND_DEFAULTS) + ['precond']}"
        )
    opts.update(solver_options)
    if opts["krylov"] not in ("bicgstab", "gmres"):
        raise ValueError(f"krylov must be 'bicgstab' or 'gmres', got {opts['krylov']!r}")
    return opts, pre


def _describe(pc: BlockPreconditioner) -> str:
    o = pc.options
    prec = "f32" if o["float32"] else "f64"
    return (f"block-triangular[AMG-{o['velocity_amg'].get('method', 'sa')} u "
            f"{o['velocity_cycle']}x{pc.velocity_cycles}, Schur {o['schur']}+{pc.mass_coef:g}I "
            f"AMG-{o['pressure_amg'].get('method', 'sa')} {o['pressure_cycle']}x"
            f"{pc.pressure_cycles}, {prec}]")


@dataclass
class _Outcome:
    x: np.ndarray
    iterations: int
    residual: float
    converged: bool
    history: list
    method: str
    attempts: list
    setup_seconds: float
    timings: dict = field(default_factory=dict)


def _solve_system(system: mac.MacSystem, rhs: np.ndarray, tol: float, opts: dict,
                  pre_opts: dict, log: Log, pc: BlockPreconditioner | None = None,
                  rss: _PeakRSS | None = None,
                  ) -> tuple[_Outcome, BlockPreconditioner | None]:
    """Solve ``K x = rhs`` with fallbacks; never raises on non-convergence."""
    n = system.n
    bnorm = float(np.linalg.norm(rhs))
    if bnorm == 0.0:
        return _Outcome(np.zeros(n), 0, 0.0, True, [0.0], "trivial (zero rhs)", [], 0.0), pc
    every = int(opts["log_every"])
    matvec = fused_matvec(system) if opts["fused_matvec"] else system.matvec
    setup = 0.0
    tk = 0.0
    best_x, best_res = np.zeros(n), 1.0
    history: list[float] = []
    attempts: list[str] = []
    iterations = 0
    method = "none"

    def run(krylov_name: str, precond: BlockPreconditioner, maxiter: int, restart: int,
            x0: np.ndarray | None) -> krylov.KrylovResult:
        if krylov_name == "gmres":
            basis = np.float32 if opts["gmres_basis_float32"] else np.float64
            return krylov.gmres(matvec, rhs, precond, x0=x0, tol=tol, restart=restart,
                                maxiter=maxiter, basis_dtype=basis, log=log, log_every=every)
        return krylov.bicgstab(matvec, rhs, precond, x0=x0, tol=tol, maxiter=maxiter,
                               log=log, log_every=every)

    plans = [(opts["krylov"], pre_opts, int(opts["maxiter"]), int(opts["restart"]))]
    if opts["fallback"]:
        # stronger: two cycles per block; for large systems keep float32 hierarchies and a
        # short restart so that the retry needs little more memory than the first attempt
        large = n > int(opts["large_unknowns"])
        strong = {**pre_opts, "velocity_cycles": 2, "pressure_cycles": 2,
                  "float32": True if large else False}
        fmax = opts["fallback_maxiter"]
        fmax = max(2 * int(opts["maxiter"]), 200) if fmax is None else int(fmax)
        plans.append(("gmres", strong, fmax, 20 if large else max(50, int(opts["restart"]))))
    for k, (kname, popts, maxiter, restart) in enumerate(plans):
        try:
            if rss is not None:
                rss.mark(f"setup{k + 1}")
            if k == 0 and pc is not None:
                precond = pc
            else:
                t = time.perf_counter()
                precond = BlockPreconditioner.build(system, log=log, **popts)
                setup += time.perf_counter() - t
                if k == 0:
                    pc = precond
            if log is not None:
                log(f"attempt {k + 1}: {kname} + {_describe(precond)} "
                    f"(setup {precond.setup_seconds:.2f} s)")
            x0 = best_x if best_res < 1.0 else None
            if rss is not None:
                rss.mark(f"krylov{k + 1}")
            res = run(kname, precond, maxiter, restart, x0)
            tk += res.seconds
        except (ArithmeticError, ValueError, np.linalg.LinAlgError, RuntimeError,
                MemoryError) as exc:
            if isinstance(exc, MemoryError) and k == 0:
                raise  # nothing to fall back on yet: fail loudly
            precond = None
            attempts.append(f"{kname}: failed ({type(exc).__name__}: {exc})")
            if log is not None:
                log(attempts[-1])
            continue
        iterations += res.iterations
        history.extend(res.history if not history else res.history[1:])
        r = res.residual if np.isfinite(res.residual) else np.inf
        line = (f"{kname}{'(' + str(restart) + ')' if kname == 'gmres' else ''} + "
                f"{_describe(precond)}: {res.iterations} it, residual {r:.3e}, "
                f"{res.seconds:.2f} s" + (f", {res.breakdown}" if res.breakdown else ""))
        attempts.append(line)
        if log is not None:
            log(line)
        if r < best_res:
            best_x, best_res = res.x, r
            method = line.split(":")[0]
        if best_res <= tol:
            return _Outcome(best_x, iterations, best_res, True, history, method, attempts,
                            setup, {"setup": setup, "krylov": tk}), pc
        # free the failed attempt's preconditioner before building the next one
        precond = pc = None  # noqa: F841
        res = None
    tdir = 0.0
    if opts["fallback"] and n <= int(opts["direct_max_unknowns"]):
        t = time.perf_counter()
        if rss is not None:
            rss.mark("direct")
        try:
            K = system.to_csr().tocsc()
            lu = spla.splu(K, permc_spec="COLAMD")
            x = lu.solve(rhs)
            r = float(np.linalg.norm(rhs - system.matvec(x))) / bnorm
            for _ in range(3):  # iterative refinement if needed
                if r <= tol or not np.isfinite(r):
                    break
                x = x + lu.solve(rhs - system.matvec(x))
                r = float(np.linalg.norm(rhs - system.matvec(x))) / bnorm
            line = f"superlu (COLAMD): residual {r:.3e}, {time.perf_counter() - t:.2f} s"
            attempts.append(line)
            history.append(r)
            if log is not None:
                log(line)
            if np.isfinite(r) and r < best_res:
                best_x, best_res, method = x, r, "superlu (COLAMD)"
            tdir = time.perf_counter() - t
        except (MemoryError, RuntimeError, ValueError) as exc:
            attempts.append(f"superlu: failed ({type(exc).__name__}: {exc})")
            if log is not None:
                log(attempts[-1])
    converged = bool(best_res <= tol)
    if not converged and log is not None:
        log(f"NOT CONVERGED: best true relative residual {best_res:.3e} > tol {tol:.1e}")
    return _Outcome(best_x, iterations, best_res, converged, history, method, attempts,
                    setup, {"setup": setup, "krylov": tk, "direct": tdir}), pc


def fused_matvec(system: mac.MacSystem) -> Callable[[np.ndarray], np.ndarray]:
    """``x -> K x`` for the saddle-point matrix of ``system``, accumulating every block
    product straight into one output vector (scipy's CSR/CSC kernels ``y += A x``): the
    same sums as :meth:`flowup.flow.mac.MacSystem.matvec` without its four temporaries
    and copies. Falls back to ``system.matvec`` if those kernels are unavailable."""
    if _sparsetools is None:
        return system.matvec
    blocks = []
    o = 0
    for a in system.A:
        m = int(a.shape[0])
        blocks.append((o, m, a))
        o += m
    nu, n_p, G = system.n_u, system.n_p, system.G

    def matvec(x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.zeros_like(x)
        u, p = x[:nu], x[nu:]
        for o, m, a in blocks:
            if m:
                _sparsetools.csr_matvec(m, m, a.indptr, a.indices, a.data, u[o : o + m],
                                        out[o : o + m])
        _sparsetools.csr_matvec(nu, n_p, G.indptr, G.indices, G.data, p, out[:nu])
        # G^T as the CSC matrix with G's CSR arrays
        _sparsetools.csc_matvec(n_p, nu, G.indptr, G.indices, G.data, u, out[nu:])
        return out

    return matvec


def _edges(voxel_size) -> tuple[float, float, float]:
    """``(h_x, h_y, h_z)`` of a scalar or per-axis voxel size."""
    return tuple(float(x) for x in np.broadcast_to(np.asarray(voxel_size, dtype=float), (3,)))  # type: ignore[return-value]


def _validate(fluid, axis, voxel_size, viscosity, driving, name) -> np.ndarray:
    f = np.asarray(fluid)
    if f.ndim != 3:
        raise ValueError(f"fluid must be 3-D, got shape {f.shape}")
    if f.dtype != bool:
        raise TypeError(f"fluid must be a boolean array, got dtype {f.dtype}")
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
    h = np.asarray(voxel_size, dtype=float)
    if h.shape not in ((), (3,)) or not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"voxel_size must be positive and finite (a number or one per "
                         f"axis), got {voxel_size!r}")
    if not (np.isfinite(viscosity) and viscosity > 0):
        raise ValueError(f"viscosity must be positive and finite, got {viscosity!r}")
    if not (np.isfinite(driving) and driving != 0):
        raise ValueError(f"{name} must be finite and non-zero, got {driving!r}")
    return f


# --------------------------------------------------------------------------- public API


def solve_stokes(
    fluid: np.ndarray,
    axis: int,
    voxel_size: float | tuple[float, float, float] = 1.0,
    viscosity: float = 1.0,
    inflow_velocity: float = 1.0,
    tol: float = 1e-8,
    mem_limit_mb: float | None = None,
    log: Log = None,
    **solver_options,
) -> StokesResult:
    """Inflow-driven MAC Stokes solve (paper eq. 16) along ``axis``.

    Parameters
    ----------
    fluid : numpy.ndarray of bool, shape (nx, ny, nz)
        Fluid cells (True). The inlet is the low end of ``axis`` (index 0), the outlet the
        high end. Cells not face-connected to the outlet carry no unknowns (zero velocity,
        NaN pressure); inlet faces on such cells are walls.
    axis : int
        Flow direction, 0, 1 or 2.
    voxel_size : float or tuple of 3 float
        Voxel edge h [m], or the edges ``(h_x, h_y, h_z)`` of anisotropic cells
        (:func:`flowup.flow.mac.spacing_ratios`).
    viscosity : float
        Dynamic viscosity mu [Pa s].
    inflow_velocity : float
        Peak U [m/s] of the inflow profile ``u_D = U [4 s(1-s)] [4 t(1-t)]`` on the inlet
        faces (``s, t`` lateral face-centre coordinates over the lateral extents).
    tol : float
        Required true relative residual of the (dimensionless) linear system.
    mem_limit_mb : float, optional
        Raise :class:`StokesMemoryError` before assembling if the estimated memory
        (:func:`estimate_memory_bytes`) exceeds this many MB.
    log : callable, optional
        Called with progress strings (e.g. ``logging.Logger.info``).
    **solver_options
        See :data:`SOLVER_DEFAULTS` and :data:`flowup.flow.precond.PRECOND_DEFAULTS`.

    Returns
    -------
    StokesResult
        ``converged`` is False (with the best residual reached) if every attempt failed;
        the function never raises because of non-convergence.
    """
    t0 = time.perf_counter()
    f = _validate(fluid, axis, voxel_size, viscosity, inflow_velocity, "inflow_velocity")
    h0, rs = mac.spacing_ratios(voxel_size)
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, axis, mem_limit_mb, log)
    with _PeakRSS() as rss:
        t = time.perf_counter()
        rss.mark("assembly")
        system = mac.assemble(f, axis, opts["wall_treatment"], opts["surface"],
                              spacing=rs)
        t_asm = time.perf_counter() - t
        if log is not None:
            dropped = int(f.sum() - system.active.sum())
            log(f"assembled {system.n} unknowns (u {system.n_u_blocks}, p {system.n_p}) in "
                f"{time.perf_counter() - t:.2f} s" +
                (f"; {dropped} fluid cells not connected to the outlet left out"
                 if dropped else ""))
        out, _ = _solve_system(system, system.rhs, tol, opts, pre, log, rss=rss)
        rss.mark("unpack")
        p, vel = mac.unpack(system, out.x)
    if log is not None:
        log(f"peak RSS by phase: {rss.summary()}")
    # dimensionless -> SI: u = U u^, p = (mu U / h0) p^
    U = float(inflow_velocity)
    pscale = viscosity * U / h0
    return StokesResult(
        pressure=p * pscale,
        velocity=tuple(v * U for v in vel),  # type: ignore[arg-type]
        fluid=system.active,
        axis=int(axis),
        periodic=False,
        driving=U,
        voxel_size=_edges(voxel_size),
        viscosity=float(viscosity),
        iterations=out.iterations,
        residual=float(out.residual),
        converged=out.converged,
        seconds=time.perf_counter() - t0,
        residual_history=np.asarray(out.history, dtype=float),
        method=out.method,
        n_unknowns=system.n,
        peak_memory_mb=max(rss.mb, 0.0),
        setup_seconds=out.setup_seconds,
        attempts=tuple(out.attempts),
        timings={"assembly": t_asm, **out.timings},
    )


def _periodic_result(system, out, direction, voxel_size, viscosity, body_force, seconds,
                     peak_mb, t_asm=0.0) -> StokesResult:
    p, vel = mac.unpack(system, out.x)
    # zero mean pressure per connected component
    lab, ncomp = mac.periodic_labels(system.active)
    if ncomp:
        means = np.bincount(lab[system.active], weights=p[system.active],
                            minlength=ncomp + 1) / np.maximum(
            np.bincount(lab[system.active], minlength=ncomp + 1), 1)
        p = np.where(system.active, p - means[lab], np.nan)
    # dimensionless -> SI: u = (f h0^2 / mu) u^, p = f h0 p^
    f = float(body_force)
    h0, _ = mac.spacing_ratios(voxel_size)
    return StokesResult(
        pressure=p * f * h0,
        velocity=tuple(v * (f * h0**2 / viscosity) for v in vel),  # type: ignore
        fluid=system.active,
        axis=int(direction),
        periodic=True,
        driving=f,
        voxel_size=_edges(voxel_size),
        viscosity=float(viscosity),
        iterations=out.iterations,
        residual=float(out.residual),
        converged=out.converged,
        seconds=seconds,
        residual_history=np.asarray(out.history, dtype=float),
        method=out.method,
        n_unknowns=system.n,
        peak_memory_mb=peak_mb,
        setup_seconds=out.setup_seconds,
        attempts=tuple(out.attempts),
        timings={"assembly": t_asm, **out.timings},
    )


def solve_periodic(
    fluid: np.ndarray,
    axis: int,
    voxel_size: float | tuple[float, float, float] = 1.0,
    viscosity: float = 1.0,
    body_force: float = 1.0,
    tol: float = 1e-8,
    mem_limit_mb: float | None = None,
    log: Log = None,
    **solver_options,
) -> StokesResult:
    """Stokes flow in a 3-periodic cell driven by a uniform body force along ``axis``.

    Solves ``-mu Lap u + grad p = f e_axis``, ``div u = 0`` in the fluid, all three
    directions periodic (the cell is the whole array), no-slip on solid cells. The
    pressure null space is removed by fixing one cell per connected fluid component and
    the returned pressure has zero mean per component. The superficial mean velocity
    ``<u_i> = K_{i,axis} f`` (average over the whole cell, zero in solid) gives a column
    of the conductivity tensor ``K = kappa / mu`` [m^2/(Pa s)].

    Parameters are as in :func:`solve_stokes`; ``body_force`` f is in Pa/m (N/m^3).
    """
    t0 = time.perf_counter()
    f = _validate(fluid, axis, voxel_size, viscosity, body_force, "body_force")
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, None, mem_limit_mb, log)
    with _PeakRSS() as rss:
        system = mac.assemble(f, None, opts["wall_treatment"], opts["surface"],
                              spacing=mac.spacing_ratios(voxel_size)[1])
        t_asm = time.perf_counter() - t0
        out, _ = _solve_system(system, mac.periodic_rhs(system, axis), tol, opts, pre, log)
    return _periodic_result(system, out, axis, voxel_size, viscosity, body_force,
                            time.perf_counter() - t0, rss.mb, t_asm)


def permeability_periodic(
    fluid: np.ndarray,
    voxel_size: float | tuple[float, float, float] = 1.0,
    viscosity: float = 1.0,
    tol: float = 1e-8,
    mem_limit_mb: float | None = None,
    log: Log = None,
    **solver_options,
) -> tuple[np.ndarray, tuple[StokesResult, StokesResult, StokesResult]]:
    """Full conductivity tensor of a periodic cell from three body-force solves.

    The matrix and the preconditioner are the same for the three directions and are set
    up once.

    Returns
    -------
    K : numpy.ndarray, shape (3, 3)
        ``K[i, j] = <u_i> / f`` for the body force along ``j`` [m^2/(Pa s)]; the
        permeability is ``viscosity * K`` [m^2]. Symmetric up to the solver tolerance
        (not symmetrised).
    results : tuple of 3 StokesResult
        The solves for forces along x, y, z.
    """
    f = _validate(fluid, 0, voxel_size, viscosity, 1.0, "body_force")
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, None, mem_limit_mb, log)
    results = []
    pc = None
    system = None
    for j in range(3):
        t0 = time.perf_counter()
        with _PeakRSS() as rss:
            if system is None:
                system = mac.assemble(f, None, opts["wall_treatment"], opts["surface"],
                                      spacing=mac.spacing_ratios(voxel_size)[1])
            if log is not None:
                log(f"periodic solve, body force along axis {j}")
            out, pc = _solve_system(system, mac.periodic_rhs(system, j), tol, opts, pre, log,
                                    pc=pc)
        results.append(_periodic_result(system, out, j, voxel_size, viscosity, 1.0,
                                        time.perf_counter() - t0, rss.mb))
    K = np.zeros((3, 3))
    ncell = f.size
    for j, res in enumerate(results):
        for i in range(3):
            u = res.velocity[i]
            K[i, j] = np.take(u, np.arange(f.shape[i]), axis=i).sum() / ncell / res.driving
    return K, tuple(results)  # type: ignore[return-value]


def cell_centred_velocity(result: StokesResult) -> np.ndarray:
    """Cell-centre velocity ``(nx, ny, nz, 3)`` [m/s]: the mean of each cell's two faces
    per component (for viewing; the staggered field is the solution)."""
    u = result.velocity
    out = np.empty(u[0].shape[:0] + tuple(np.asarray(result.pressure).shape) + (3,))
    for d in range(3):
        a = np.moveaxis(u[d], d, 0)
        out[..., d] = np.moveaxis(0.5 * (a[1:] + a[:-1]), 0, d)
    return out


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far [MB] (``getrusage``)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
