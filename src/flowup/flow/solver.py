"""Public Stokes solves: inflow-driven (paper eq. 16) and periodic homogenisation cells.

See :mod:`flowup.flow.mac` for the grid and discretisation conventions and
``docs/flow.md`` for the solver design, the wall treatment study and the benchmarks.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

try:  # the in-place kernels behind scipy's CSR/CSC products (see fused_matvec)
    from scipy.sparse import _sparsetools
except ImportError:  # pragma: no cover
    _sparsetools = None

from flowup.flow import krylov, mac
from flowup.flow.memory import PeakRSS
from flowup.flow.precond import PRECOND_DEFAULTS, BlockPreconditioner
from flowup.flow.result import StokesResult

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
    "cut": None,  # flow.cutcell.CutCells: cut-cell continuity (flow.boundary: cutcell)
    # decoupled velocity unknowns (a row that is its diagonal alone) solved for exactly
    # and left out of the Krylov system (mac.Eliminated): same solution, fewer
    # unknowns (13 % of the cut-cell velocity unknowns at 200^3)
    "eliminate": True,
    # flux-free cells (one open face, then the branches they end) and their faces taken
    # out of the system exactly (mac.DeadEnds): same solution, fewer unknowns (0.35 M of
    # the 3.8 M cut-cell pressure cells at 200^3; docs/flow.md "Dead ends are eliminated")
    "eliminate_dead_ends": True,
    # sub-voxel walls in the viscous rows (mac.SURFACE_SCHEMES; "auto": Shortley-Weller
    # with cut cells, Gibou without; docs/flow.md)
    "surface_scheme": "auto",
    "log_every": 10,  # log the Krylov residual every this many iterations
    "fused_matvec": True,  # saddle-point product without temporaries (False: MacSystem's)
}

#: solver options that reproduce the configuration before issue 13 (for benchmarks and
#: the equivalence test): no coarse-operator filtering in the velocity AMG, P stored in
#: CSR beside R, unfused matrix-vector product, every dead-end cell kept, the uniform
#: short-wave term 0.5 I in the Schur approximation
LEGACY_OPTIONS: dict = {
    "fused_matvec": False,
    "mass": "identity",
    "eliminate_dead_ends": False,
    "velocity_amg": {"method": "sa"},
    "store_prolongation": True,
    "velocity_sweeps": (1, 1),
    "pressure_sweeps": (1, 1),
}

#: solver options that reproduce the defaults of the first issue-13 step (filtered
#: velocity AMG, R = P^T only, fused product) with the symmetric V(1,1)/W(1,1) cycles,
#: before the cycles lost their pre-smoothing and the velocity aggregates their constant
#: candidate (benchmarks, equivalence test; the coarse levels' candidates are the
#: aggregate norms in every configuration since 2026-12-22, docs/flow.md "Candidates";
#: the dead-end cells are kept, as before 2026-12-22, 14:00 UTC, and the short-wave
#: term is 0.5 I, as before 2026-12-24)
PREVIOUS_OPTIONS: dict = {
    "eliminate_dead_ends": False,
    "mass": "identity",
    "velocity_amg": {"method": "sa", "filter_coarse": 0.02},
    "velocity_sweeps": (1, 1),
    "pressure_sweeps": (1, 1),
}

#: bytes per unknown and per grid cell for :func:`estimate_memory_bytes` (measured on
#: the benchmark packings with the default options, see docs/flow.md; conservative)
_BYTES_PER_UNKNOWN = 280.0
_BYTES_PER_CELL = 50.0


class StokesMemoryError(MemoryError):
    """The estimated memory of a solve exceeds the allowed limit."""


# --------------------------------------------------------------------------- helpers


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
    vs, ps = (tuple(int(v) for v in o[k]) for k in ("velocity_sweeps", "pressure_sweeps"))
    mass = "M^-1" if pc.mass_term is not None else "I"  # M: the local Schur diagonal
    return (f"block-triangular[AMG-{o['velocity_amg'].get('method', 'sa')} u "
            f"{o['velocity_cycle']}{vs}x{pc.velocity_cycles}, Schur {o['schur']}+"
            f"{pc.mass_coef:g}{mass} AMG-{o['pressure_amg'].get('method', 'sa')} "
            f"{o['pressure_cycle']}{ps}x{pc.pressure_cycles}, {prec}]")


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
                  rss: PeakRSS | None = None,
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
    el = system.eliminated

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
        if el is not None:  # minus the eliminated faces' conductance: out_p -= C p
            Ge = el.gradient
            q = np.zeros(Ge.shape[0])
            _sparsetools.csr_matvec(Ge.shape[0], n_p, Ge.indptr, Ge.indices, Ge.data, p, q)
            q /= -el.diagonal
            _sparsetools.csc_matvec(n_p, Ge.shape[0], Ge.indptr, Ge.indices, Ge.data, q,
                                    out[nu:])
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


def _assemble(fluid: np.ndarray, axis: int | None, opts: dict,
              spacing: tuple[float, float, float]) -> mac.MacSystem:
    """:func:`flowup.flow.mac.assemble` with the assembly keys of the solver options."""
    return mac.assemble(fluid, axis, opts["wall_treatment"], opts["surface"],
                        apertures=_apertures(fluid, opts["cut"]),
                        eliminate=opts["eliminate"],
                        eliminate_dead_ends=opts["eliminate_dead_ends"],
                        surface_scheme=opts["surface_scheme"], spacing=spacing)


def _apertures(fluid: np.ndarray, cut) -> tuple[np.ndarray, ...] | None:
    """Open apertures of a :class:`~flowup.flow.cutcell.CutCells` (None: none), checked
    against the pressure mask the caller passes (``cut.fluid``)."""
    if cut is None:
        return None
    if cut.shape != fluid.shape:
        raise ValueError(f"cut-cell fractions {cut.shape} do not match the fluid "
                         f"mask {fluid.shape}")
    if not np.array_equal(cut.fluid, fluid):
        raise ValueError("with cut-cell continuity the fluid mask must be cut.fluid "
                         "(cells with volume fraction >= phi_min)")
    return cut.flux_weights()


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

    Examples
    --------
    Flow along x through an open 16 x 8 x 8 box (a square duct: the domain walls are
    no-slip), water-like viscosity, 10 um voxels. The solve converges to the requested
    true residual and carries the same flux through every cross-section:

    >>> import numpy as np
    >>> fluid = np.ones((16, 8, 8), dtype=bool)
    >>> r = solve_stokes(fluid, 0, voxel_size=1e-5, viscosity=1e-3, inflow_velocity=1e-3)
    >>> bool(r.converged), bool(r.residual <= 1e-8), r.pressure.shape
    (True, True, (16, 8, 8))
    >>> flux = r.velocity[0].sum(axis=(1, 2))  # 17 face planes normal to x
    >>> bool(np.allclose(flux, flux[0], rtol=1e-6))
    True
    """
    t0 = time.perf_counter()
    f = _validate(fluid, axis, voxel_size, viscosity, inflow_velocity, "inflow_velocity")
    h0, rs = mac.spacing_ratios(voxel_size)
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, axis, mem_limit_mb, log)
    with PeakRSS() as rss:
        t = time.perf_counter()
        rss.mark("assembly")
        system = _assemble(f, axis, opts, rs)
        t_asm = time.perf_counter() - t
        if log is not None:
            dropped = int(f.sum() - system.active.sum())
            log(f"assembled {system.n} unknowns (u {system.n_u_blocks}, p {system.n_p}) in "
                f"{time.perf_counter() - t:.2f} s" +
                (f"; {dropped} fluid cells not connected to the outlet left out"
                 if dropped else "") +
                (f"; {system.dead_ends.cells.size} flux-free dead-end cells eliminated"
                 if system.dead_ends is not None else ""))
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
    p, vel = mac.unpack(system, out.x, direction)
    # zero mean pressure per connected component (the assembly's components: with
    # cut-cell apertures cells connect through open faces only)
    ncomp = int(system.pinned_cells.size)
    lab = system.component_labels()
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
    directions periodic (the cell is the whole array), no-slip on solid cells. Fluid
    components that do not wrap around the cell are closed pores, at rest under the body
    force: they carry no unknowns (zero velocity, NaN pressure, left out of
    ``StokesResult.fluid``; :func:`flowup.flow.mac.wrapping`). The pressure null space is
    removed by fixing one cell per remaining component and the returned pressure has zero
    mean per component. The superficial mean velocity
    ``<u_i> = K_{i,axis} f`` (average over the whole cell, zero in solid) gives a column
    of the conductivity tensor ``K = kappa / mu`` [m^2/(Pa s)].

    Parameters are as in :func:`solve_stokes`; ``body_force`` f is in Pa/m (N/m^3).
    """
    t0 = time.perf_counter()
    f = _validate(fluid, axis, voxel_size, viscosity, body_force, "body_force")
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, None, mem_limit_mb, log)
    with PeakRSS() as rss:
        system = _assemble(f, None, opts, mac.spacing_ratios(voxel_size)[1])
        t_asm = time.perf_counter() - t0
        out, _ = _solve_system(system, mac.periodic_rhs(system, axis), tol, opts, pre, log)
    return _periodic_result(system, out, axis, voxel_size, viscosity, body_force,
                            time.perf_counter() - t0, rss.mb, t_asm)


def conductivity_column(result: StokesResult) -> np.ndarray:
    """Column ``axis`` of the conductivity tensor from one periodic solve: ``K[i, axis] =
    <u_i> / f``, the superficial mean velocity over the whole cell per unit body force
    [m^2/(Pa s)]."""
    if not result.periodic:
        raise ValueError("conductivity_column needs a periodic solve (solve_periodic)")
    shape = result.pressure.shape
    ncell = result.pressure.size
    return np.array([np.take(result.velocity[i], np.arange(shape[i]), axis=i).sum()
                     for i in range(3)]) / ncell / result.driving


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

    Examples
    --------
    A periodic plane slit, n = 8 fluid cells across z and one solid layer: the discrete
    solution is the plane Poiseuille parabola with the walls half a cell beyond the last
    faces, so ``K_xx mu / h^2 = n^2/12 (1 + 2/n^2) n/(n + 1) = 44/9`` exactly (the last
    factor is the fluid fraction of the cell); no flow across the slit:

    >>> import numpy as np
    >>> fluid = np.ones((2, 2, 9), dtype=bool)
    >>> fluid[:, :, 8] = False
    >>> K, _ = permeability_periodic(fluid, voxel_size=1e-5, viscosity=1e-3)
    >>> round(float(K[0, 0] * 1e-3 / 1e-5**2), 6), round(44 / 9, 6)
    (4.888889, 4.888889)
    >>> bool(abs(K[2, 2]) < 1e-12 * K[0, 0])
    True
    """
    f = _validate(fluid, 0, voxel_size, viscosity, 1.0, "body_force")
    opts, pre = _split_options(dict(solver_options))
    _check_memory(f, None, mem_limit_mb, log)
    results = []
    pc = None
    system = None
    for j in range(3):
        t0 = time.perf_counter()
        with PeakRSS() as rss:
            if system is None:
                system = _assemble(f, None, opts, mac.spacing_ratios(voxel_size)[1])
            if log is not None:
                log(f"periodic solve, body force along axis {j}")
            out, pc = _solve_system(system, mac.periodic_rhs(system, j), tol, opts, pre, log,
                                    pc=pc)
        results.append(_periodic_result(system, out, j, voxel_size, viscosity, 1.0,
                                        time.perf_counter() - t0, rss.mb))
    K = np.column_stack([conductivity_column(res) for res in results])
    return K, tuple(results)  # type: ignore[return-value]


def cell_centred_velocity(vx: np.ndarray | StokesResult, vy: np.ndarray | None = None,
                          vz: np.ndarray | None = None) -> np.ndarray:
    """Cell-centred velocity from MAC face values (for viewing and the flow summaries; the
    staggered field is the solution).

    Parameters
    ----------
    vx, vy, vz : numpy.ndarray
        Face velocities, m/s, shapes (nx+1, ny, nz), (nx, ny+1, nz), (nx, ny, nz+1), as in
        :attr:`StokesResult.velocity` (``cell_centred_velocity(*result.velocity)``).
        Passing a :class:`StokesResult` alone is deprecated.

    Returns
    -------
    numpy.ndarray
        Shape (nx, ny, nz, 3), m/s: the mean of the two faces of each cell per component.

    Raises
    ------
    ValueError
        If the three shapes are not the faces of one grid.

    Examples
    --------
    Two cells along x with face values 0, 1, 2 m/s and a uniform 4 m/s along z:

    >>> import numpy as np
    >>> vx = np.array([0.0, 1.0, 2.0]).reshape(3, 1, 1)
    >>> vy = np.zeros((2, 2, 1))
    >>> vz = np.full((2, 1, 2), 4.0)
    >>> cell_centred_velocity(vx, vy, vz)[:, 0, 0]
    array([[0.5, 0. , 4. ],
           [1.5, 0. , 4. ]])
    """
    if vy is None and vz is None and hasattr(vx, "velocity"):
        warnings.warn("cell_centred_velocity(result) is deprecated; pass the face arrays: "
                      "cell_centred_velocity(*result.velocity)", FutureWarning, stacklevel=2)
        vx, vy, vz = vx.velocity
    vx, vy, vz = (np.asarray(v, dtype=float) for v in (vx, vy, vz))
    nx, ny, nz = vx.shape[0] - 1, vy.shape[1] - 1, vz.shape[2] - 1
    expected = ((nx + 1, ny, nz), (nx, ny + 1, nz), (nx, ny, nz + 1))
    if (vx.shape, vy.shape, vz.shape) != expected:
        raise ValueError(
            f"staggered shapes {vx.shape}, {vy.shape}, {vz.shape} do not match a "
            f"({nx}, {ny}, {nz}) grid (expected {expected})"
        )
    out = np.empty((nx, ny, nz, 3))
    out[..., 0] = 0.5 * (vx[:-1] + vx[1:])
    out[..., 1] = 0.5 * (vy[:, :-1] + vy[:, 1:])
    out[..., 2] = 0.5 * (vz[:, :, :-1] + vz[:, :, 1:])
    return out
