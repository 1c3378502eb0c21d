"""Three-field discretization of the 1D nonlinear Biot model (paper §6.2, (24)-(25)).

Grid: ``M`` uniform cells of size ``h`` on ``(0, L)``; vertices ``x_i = i h``.

* displacement ``u``: continuous piecewise linears (values at the ``M + 1`` vertices);
* pressure ``p``: piecewise constants (cell centres);
* flux ``q``: lowest-order Raviart-Thomas, i.e. one value per vertex ("face"); with the
  trapezoidal rule for the ``K^{-1}`` mass matrix (cell-centred finite differences) the
  flux eliminates to ``q_i = -T_i (p_i - p_{i-1})`` with harmonic-mean transmissibilities
  ``T_i = 1 / (h/(2K_{i-1}) + h/(2K_i))``, ``K = kappa / mu_f``, and ``T_0 = 2 K_0 / h`` at
  the Dirichlet end ``p(0) = 0``; ``q_M = 0`` (no flux at ``x = L``).

Backward Euler with the permeability time-lagged (25a): step ``n`` uses
``kappa(eta^{n-1})`` cell-wise, then ``eta^n = eta^{n-1} + (1 - eta^{n-1}) div_h(u^n -
u^{n-1})`` (25b) and ``kappa^n = kappa(eta^n)`` (25c).  Optionally a Picard iteration on
``eta`` within each step makes the step consistent with (24).

Per step, the discrete equations (multiplied by ``h`` resp. integrated over a cell) are

    (lambda+2mu)/h (2u_i - u_{i-1} - u_{i+1}) + alpha (p_i - p_{i-1}) = 0,   0 < i < M
    c0 h (p_i - p_i^old) + alpha ((u_{i+1}-u_i) - (u_{i+1}-u_i)^old)
        + tau (q_{i+1} - q_i) = tau h f_i

The fast path (``method="banded"``) solves them with the unknowns interleaved
``[u_0, p_0, u_1, p_1, ..., p_{M-1}, u_M]`` -- a pentadiagonal matrix -- by LAPACK banded
LU (LAPACK ``gbsv``); ``method="three_field"`` assembles the full block
system (24) in (U, P, Q) with ``scipy.sparse`` and solves it with ``spsolve`` (reference
implementation for tests).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from scipy.linalg import get_lapack_funcs
from scipy.sparse.linalg import spsolve

from flowup.biot.params import BiotParameters, PicardOptions
from flowup.biot.permeability import PermeabilityModel
from flowup.fit.lookup import PermeabilityExtrapolationWarning

Method = Literal["banded", "three_field"]


# --------------------------------------------------------------------------- helpers
def grid(params: BiotParameters) -> tuple[np.ndarray, np.ndarray]:
    """Vertex and cell-centre coordinates [m], shapes (M+1,) and (M,)."""
    x_nodes = np.linspace(0.0, params.length, params.n_cells + 1)
    x_cells = 0.5 * (x_nodes[:-1] + x_nodes[1:])
    return x_nodes, x_cells


def source_profile(params: BiotParameters) -> np.ndarray:
    """Cell-averaged source rate [1/s]: ``rate * |cell & (x0, x1)| / h``."""
    x_nodes, _ = grid(params)
    s = params.source
    overlap = np.clip(np.minimum(x_nodes[1:], s.x1) - np.maximum(x_nodes[:-1], s.x0), 0, None)
    return s.rate * overlap / params.h


def source_active(params: BiotParameters, t: float) -> bool:
    """Whether the source is on at time level ``t`` (``t <= t_off`` up to round-off)."""
    return t <= params.source.t_off + 1e-9 * params.tau


def transmissibilities(conductivity: np.ndarray, h: float) -> np.ndarray:
    """Face transmissibilities [m/(Pa s)] from cell conductivities ``K = kappa/mu_f``.

    Returns shape (M+1,): ``T_0 = 2K_0/h`` (Dirichlet face), harmonic means inside,
    ``T_M = 0`` (no-flux face).
    """
    K = np.asarray(conductivity, dtype=float)
    T = np.empty(K.size + 1)
    T[0] = 2.0 * K[0] / h
    T[1:-1] = 2.0 / (h / K[:-1] + h / K[1:])
    T[-1] = 0.0
    return T


def face_flux(p: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Darcy flux at the M+1 vertices [m/s] (positive in +x), ``q_M = 0``."""
    q = np.empty(p.size + 1)
    q[0] = -T[0] * p[0]
    q[1:-1] = -T[1:-1] * np.diff(p)
    q[-1] = 0.0
    return q


# --------------------------------------------------------------------------- banded path
class _BandedSystem:
    """Pentadiagonal system in interleaved ordering; static part assembled once."""

    def __init__(self, params: BiotParameters) -> None:
        M, h = params.n_cells, params.h
        E, a = params.constrained_modulus, params.biot_alpha
        self.M, self.h, self.tau, self.c0, self.alpha = M, h, params.tau, params.c0, a
        N = 2 * M + 1
        ab = np.zeros((5, N))
        # ab[2 + i - j, j] = A[i, j]
        diag, sup1, sub1, sup2, sub2 = ab[2], ab[1, 1:], ab[3, :-1], ab[0, 2:], ab[4, :-2]
        # u rows (even j): interior vertices
        diag[2:-2:2] = 2.0 * E / h
        sup2[2::2] = -E / h            # A[2i, 2i+2], i = 1..M-1
        sub2[0:-2:2] = -E / h          # A[2i, 2i-2], i = 1..M-1  (stored at column 2i-2)
        sup1[2:-1:2] = a               # A[2i, 2i+1] (p_i)
        sub1[1:-1:2] = -a              # A[2i, 2i-1] (p_{i-1}), stored at column 2i-1
        # p rows (odd j = 2i+1): A[2i+1, 2i+2] = alpha (u_{i+1}), A[2i+1, 2i] = -alpha (u_i)
        sup1[1::2] = a
        sub1[0::2] = -a
        # left boundary row 0
        if params.traction_left is None:
            diag[0] = 1.0
            sup1[0] = 0.0
            sup2[0] = 0.0
            sub1[0] = 0.0              # A[1, 0]: u_0 column in p_0 row (u_0 = 0)
        else:
            diag[0] = E / h
            sup1[0] = a
            sup2[0] = -E / h
        # right boundary row 2M (u_M = 0)
        diag[-1] = 1.0
        sub1[-1] = 0.0                 # A[2M, 2M-1]
        sub2[-1] = 0.0                 # A[2M, 2M-2]
        sup1[-1] = 0.0                 # A[2M-1, 2M]: u_M column in p_{M-1} row
        # LAPACK gbsv storage: kl = 2 extra rows on top for the LU fill-in
        self.static = np.vstack([np.zeros((2, N)), ab])
        (self._gbsv,) = get_lapack_funcs(("gbsv",), (self.static,))
        self.traction = 0.0 if params.traction_left is None else float(params.traction_left)

    def solve(self, T: np.ndarray, u_old: np.ndarray, p_old: np.ndarray,
              f_cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M, h, tau, c0, a = self.M, self.h, self.tau, self.c0, self.alpha
        ab = self.static.copy()  # band rows shifted by 2 (fill-in rows on top)
        ab[4, 1::2] = c0 * h + tau * (T[:-1] + T[1:])
        ab[2, 3::2] = -tau * T[1:-1]   # A[2i+1, 2i+3] = -tau T_{i+1}, i = 0..M-2
        ab[6, 1:-2:2] = -tau * T[1:-1]  # A[2i+1, 2i-1] = -tau T_i, i = 1..M-1
        rhs = np.zeros(2 * M + 1)
        rhs[0] = self.traction
        rhs[1::2] = c0 * h * p_old + a * np.diff(u_old) + tau * h * f_cells
        _, _, z, info = self._gbsv(2, 2, ab, rhs, overwrite_ab=True, overwrite_b=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded Biot system singular (gbsv info={info})")
        return z[0::2], z[1::2]


# --------------------------------------------------------------------------- three-field
def assemble_three_field(
    params: BiotParameters,
    conductivity: np.ndarray,
    u_old: np.ndarray,
    p_old: np.ndarray,
    f_cells: np.ndarray,
) -> tuple[sp.csr_matrix, np.ndarray, tuple[slice, slice, slice]]:
    """Monolithic block system (24) of one backward-Euler step in ``(U, P, Q)``.

    ::

        [ A_uu        -alpha A_pu   0          ] [U]   [F]
        [ alpha A_pu^T  M_pp         tau A_qp   ] [P] = [G]
        [ 0            -A_qp^T      M_qq       ] [Q]   [H]

    ``U``: M+1 vertex displacements (Dirichlet rows are identities), ``P``: M cell
    pressures, ``Q``: fluxes at faces 0..M-1 (``q_M = 0`` is eliminated). ``M_qq`` is the
    trapezoidal (lumped) RT0 mass matrix with entries ``h/(2K_{i-1}) + h/(2K_i)``.

    Parameters
    ----------
    params : BiotParameters
    conductivity : numpy.ndarray
        Cell conductivities ``kappa / mu_f`` [m^2/(Pa s)], shape (M,).
    u_old, p_old : numpy.ndarray
        Previous displacement [m] (M+1,) and pressure [Pa] (M,).
    f_cells : numpy.ndarray
        Cell source rate [1/s] at the new time level, shape (M,).

    Returns
    -------
    (scipy.sparse.csr_matrix, numpy.ndarray, (slice, slice, slice))
        Matrix, right-hand side and the slices of U, P, Q in the unknown vector.
    """
    M, h, tau = params.n_cells, params.h, params.tau
    E, a, c0 = params.constrained_modulus, params.biot_alpha, params.c0
    K = np.asarray(conductivity, dtype=float)
    nu, npp, nq = M + 1, M, M
    cells = np.arange(M)
    # A_uu: P1 stiffness (lambda+2mu) int u' v', Dirichlet rows replaced by identities
    main = np.full(nu, 2.0 * E / h)
    lower = np.full(nu - 1, -E / h)   # A_uu[i+1, i]
    upper = np.full(nu - 1, -E / h)   # A_uu[i, i+1]
    F = np.zeros(nu)
    if params.traction_left is None:
        main[0], upper[0] = 1.0, 0.0
    else:
        main[0] = E / h
        F[0] = params.traction_left
    main[M], lower[M - 1] = 1.0, 0.0
    A_uu = sp.diags([lower, main, upper], [-1, 0, 1], format="csr")
    # A_pu[i, j] = -int_{K_j} phi_i' (so -alpha A_pu P = +alpha (p_i - p_{i-1}) at vertex i);
    # rows of Dirichlet vertices are dropped
    rows = np.concatenate([cells, cells + 1])
    cols = np.concatenate([cells, cells])
    vals = np.concatenate([-np.ones(M), np.ones(M)])
    keep = rows != M
    if params.traction_left is None:
        keep &= rows != 0
    A_pu = sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(nu, npp))
    # D = A_pu^T before the Dirichlet rows were dropped: (D u)_j = u_{j+1} - u_j
    D = sp.csr_matrix(
        (np.concatenate([-np.ones(M), np.ones(M)]),
         (np.concatenate([cells, cells]), np.concatenate([cells, cells + 1]))),
        shape=(npp, nu),
    )
    # A_qp[j, k] = int_{K_j} div w_k for faces k = 0..M-1 (w_M eliminated by q_M = 0)
    A_qp = sp.csr_matrix(
        (np.concatenate([-np.ones(M), np.ones(M - 1)]),
         (np.concatenate([cells, cells[:-1]]), np.concatenate([cells, cells[:-1] + 1]))),
        shape=(npp, nq),
    )
    mqq = np.empty(nq)
    mqq[0] = h / (2.0 * K[0])
    mqq[1:] = h / (2.0 * K[:-1]) + h / (2.0 * K[1:])
    M_pp = sp.identity(npp, format="csr") * (c0 * h)
    M_qq = sp.diags(mqq, format="csr")
    A = sp.bmat(
        [
            [A_uu, -a * A_pu, None],
            [a * D, M_pp, tau * A_qp],
            [None, -A_qp.T, M_qq],
        ],
        format="csr",
    )
    G = a * (D @ u_old) + c0 * h * p_old + tau * h * f_cells
    H = np.zeros(nq)  # p(0) = 0 enters through the natural boundary term
    rhs = np.concatenate([F, G, H])
    slices = (slice(0, nu), slice(nu, nu + npp), slice(nu + npp, nu + npp + nq))
    return A, rhs, slices


# --------------------------------------------------------------------------- results
_SERIES = (
    "time",
    "max_abs_u",
    "max_abs_p",
    "max_p",
    "eta_min",
    "eta_max",
    "kappa_min",
    "kappa_max",
    "injected",
    "drained",
    "stored",
    "picard_iterations",
    "picard_change",
    "extrapolated",
)
SERIES_UNITS = {
    "time": "s",
    "max_abs_u": "m",
    "max_abs_p": "Pa",
    "max_p": "Pa",
    "eta_min": "1",
    "eta_max": "1",
    "kappa_min": "m^2",
    "kappa_max": "m^2",
    "injected": "m",
    "drained": "m",
    "stored": "m",
    "picard_iterations": "1",
    "picard_change": "1",
    "extrapolated": "1",
}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class BiotResult:
    """Profiles at stored times and per-step scalar series of one Biot run.

    Attributes
    ----------
    params : BiotParameters
    permeability : dict
        ``describe()`` of the permeability model.
    picard : PicardOptions
    method : str
        ``"banded"`` or ``"three_field"``.
    x_nodes : numpy.ndarray
        Vertex coordinates [m], (M+1,).
    x_cells : numpy.ndarray
        Cell centres [m], (M,).
    steps : numpy.ndarray
        Stored step indices (0 = initial state), (S,).
    times : numpy.ndarray
        Stored times [s], (S,).
    u : numpy.ndarray
        Displacement at vertices [m], (S, M+1).
    p : numpy.ndarray
        Pressure at cell centres [Pa], (S, M).
    eta : numpy.ndarray
        Porosity per cell [1], (S, M).
    kappa : numpy.ndarray
        Permeability per cell ``kappa(eta)`` [m^2], (S, M) (the value used in the next step).
    q : numpy.ndarray
        Darcy flux at vertices [m/s], (S, M+1) (zero at t = 0).
    series : Mapping[str, numpy.ndarray]
        Per time level n = 0..N (length N+1): ``time`` [s], ``max_abs_u`` [m], ``max_abs_p``,
        ``max_p`` [Pa], ``eta_min``, ``eta_max`` [1], ``kappa_min``, ``kappa_max`` [m^2],
        cumulative ``injected``, ``drained`` (out through x = 0) and ``stored`` (change of
        fluid content ``int c0 p + alpha div u``) fluid volumes per unit area [m],
        ``picard_iterations`` (solves in the step), ``picard_change`` (last porosity
        change of the iteration), ``extrapolated`` (permeability look-up left its data).
    """

    params: BiotParameters
    permeability: Mapping[str, Any]
    picard: PicardOptions
    method: str
    x_nodes: np.ndarray
    x_cells: np.ndarray
    steps: np.ndarray
    times: np.ndarray
    u: np.ndarray
    p: np.ndarray
    eta: np.ndarray
    kappa: np.ndarray
    q: np.ndarray
    series: Mapping[str, np.ndarray] = field(default_factory=dict)

    def profile_index(self, t: float) -> int:
        """Index into the stored profiles of the stored time closest to ``t`` [s]."""
        return int(np.argmin(np.abs(self.times - t)))

    @property
    def mass_balance_error(self) -> float:
        """``max_n |injected - stored - drained|`` [m] (round-off for a correct scheme)."""
        s = self.series
        return float(np.max(np.abs(s["injected"] - s["stored"] - s["drained"])))


# --------------------------------------------------------------------------- simulate
def _store_steps(params: BiotParameters, times: Iterable[float], every: int | None) -> np.ndarray:
    n_steps = params.n_steps
    chosen = {0, n_steps}
    for t in times:
        t = float(t)
        if not (0 <= t <= n_steps * params.tau * (1 + 1e-12)):
            raise ValueError(f"store time {t} outside [0, {n_steps * params.tau}]")
        chosen.add(int(round(t / params.tau)))
    if every is not None:
        if every < 1:
            raise ValueError(f"store_every must be >= 1, got {every}")
        chosen.update(range(0, n_steps + 1, every))
    return np.array(sorted(chosen), dtype=int)


def simulate(
    params: BiotParameters,
    permeability: PermeabilityModel,
    times_to_store: Iterable[float] = (),
    store_every: int | None = None,
    picard: PicardOptions | None = None,
    method: Method = "banded",
) -> BiotResult:
    """Run the 1D nonlinear Biot model (21) with (25a)-(25c) from ``t = 0`` to ``t_end``.

    Parameters
    ----------
    params : BiotParameters
        Problem data and grid (SI units).
    permeability : PermeabilityModel
        ``kappa(eta)`` [m^2], evaluated cell-wise from the previous step's porosity.
    times_to_store : iterable of float
        Times [s] whose profiles are kept (nearest time level); ``t = 0`` and ``t_end`` are
        always kept.
    store_every : int, optional
        Also keep every ``store_every``-th time level.
    picard : PicardOptions, optional
        Iterate on the porosity within each step (default: time-lagging, one solve).
    method : {"banded", "three_field"}
        Pentadiagonal eliminated system (fast) or the full block system (24) (reference).

    Returns
    -------
    BiotResult

    Warns
    -----
    PermeabilityExtrapolationWarning
        Once per run, if a table look-up left its porosity range (count of steps given).
    """
    picard = picard or PicardOptions()
    if method not in ("banded", "three_field"):
        raise ValueError(f"method must be 'banded' or 'three_field', got {method!r}")
    M, h, tau, n_steps = params.n_cells, params.h, params.tau, params.n_steps
    alpha, c0, mu_f = params.biot_alpha, params.c0, params.viscosity
    x_nodes, x_cells = grid(params)
    f_on = source_profile(params)
    f_off = np.zeros(M)
    system = _BandedSystem(params) if method == "banded" else None
    store = _store_steps(params, times_to_store, store_every)
    S = store.size
    U = np.zeros((S, M + 1))
    P = np.zeros((S, M))
    ETA = np.zeros((S, M))
    KAP = np.zeros((S, M))
    Qs = np.zeros((S, M + 1))
    series = {k: np.zeros(n_steps + 1) for k in _SERIES}

    u = np.zeros(M + 1)
    p = np.zeros(M)
    eta = np.full(M, params.eta0)
    n_extrap = 0

    def kappa_of(e: np.ndarray) -> tuple[np.ndarray, bool]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", PermeabilityExtrapolationWarning)
            k = np.asarray(permeability(e), dtype=float)
        extrap = False
        for w in caught:
            if issubclass(w.category, PermeabilityExtrapolationWarning):
                extrap = True
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if k.shape != e.shape or np.any(~(k > 0)) or np.any(~np.isfinite(k)):
            raise FloatingPointError(
                f"permeability model returned non-positive/non-finite values "
                f"(porosity range {float(e.min()):.6g}..{float(e.max()):.6g})"
            )
        return k, extrap

    kappa, extrap = kappa_of(eta)
    series["extrapolated"][0] = extrap
    injected = drained = 0.0
    content0 = 0.0  # initial fluid content int c0 p + alpha div u (p = 0, u = 0)
    si = 0

    def record(n: int, t: float, iters: int, change: float) -> None:
        s = series
        s["time"][n] = t
        s["max_abs_u"][n] = np.max(np.abs(u))
        s["max_abs_p"][n] = np.max(np.abs(p))
        s["max_p"][n] = np.max(p)
        s["eta_min"][n] = eta.min()
        s["eta_max"][n] = eta.max()
        s["kappa_min"][n] = kappa.min()
        s["kappa_max"][n] = kappa.max()
        s["injected"][n] = injected
        s["drained"][n] = drained
        s["stored"][n] = h * np.sum(c0 * p + alpha * np.diff(u) / h) - content0
        s["picard_iterations"][n] = iters
        s["picard_change"][n] = change

    def keep(idx: int, q: np.ndarray) -> None:
        U[idx], P[idx], ETA[idx], KAP[idx], Qs[idx] = u, p, eta, kappa, q

    q = np.zeros(M + 1)
    record(0, 0.0, 0, 0.0)
    if store[0] == 0:
        keep(0, q)
        si = 1

    for n in range(1, n_steps + 1):
        t = n * tau
        f = f_on if source_active(params, t) else f_off
        eta_iter = eta
        kap_iter = kappa
        iters = 0
        change = 0.0
        step_extrap = False
        while True:
            T = transmissibilities(kap_iter / mu_f, h)
            if system is not None:
                u_new, p_new = system.solve(T, u, p, f)
            else:
                A, rhs, (su, spp, _) = assemble_three_field(params, kap_iter / mu_f, u, p, f)
                z = spsolve(A.tocsc(), rhs)
                u_new, p_new = z[su], z[spp]
            iters += 1
            eta_new = eta + (1.0 - eta) * np.diff(u_new - u) / h
            if not picard.enabled:
                break
            change = float(np.max(np.abs(eta_new - eta_iter)))
            if change < picard.tol:
                break
            if iters >= picard.max_iter:
                raise RuntimeError(
                    f"Picard iteration on porosity did not converge in {picard.max_iter} "
                    f"iterations at t = {t:.6g} s (last change {change:.3e})"
                )
            eta_iter = eta_new
            kap_iter, ex = kappa_of(eta_iter)
            step_extrap |= ex
        if np.any(~(eta_new > 0)) or np.any(~(eta_new < 1)):
            raise FloatingPointError(f"porosity left (0, 1) at t = {t:.6g} s")
        q = face_flux(p_new, T)
        injected += tau * h * float(np.sum(f))
        drained += -tau * q[0]
        u, p, eta = u_new, p_new, eta_new
        kappa, extrap = kappa_of(eta)
        step_extrap |= extrap
        series["extrapolated"][n] = step_extrap
        n_extrap += bool(step_extrap)
        record(n, t, iters, change)
        if si < S and store[si] == n:
            keep(si, q)
            si += 1

    if n_extrap:
        warnings.warn(
            f"permeability look-up extrapolated (policy of the table) in {n_extrap} of "
            f"{n_steps} steps; porosity range of the run "
            f"{series['eta_min'].min():.6g}..{series['eta_max'].max():.6g}",
            PermeabilityExtrapolationWarning,
            stacklevel=2,
        )
    series["picard_iterations"] = series["picard_iterations"].astype(np.int64)
    series["extrapolated"] = series["extrapolated"].astype(bool)
    times = store * tau
    return BiotResult(
        params=params,
        permeability=MappingProxyType(dict(permeability.describe())),
        picard=picard,
        method=method,
        x_nodes=_readonly(x_nodes),
        x_cells=_readonly(x_cells),
        steps=_readonly(store),
        times=_readonly(times),
        u=_readonly(U),
        p=_readonly(P),
        eta=_readonly(ETA),
        kappa=_readonly(KAP),
        q=_readonly(Qs),
        series=MappingProxyType({k: _readonly(v) for k, v in series.items()}),
    )


# --------------------------------------------------------------------------- metrics
def metrics(result: BiotResult, at: float | None = None) -> dict[str, Any]:
    """Table-3 style summary of a run.

    Parameters
    ----------
    result : BiotResult
    at : float, optional
        Time [s] of the snapshot metrics; default the source's ``t_off`` (``t_end`` if the
        source never stops within the run).

    Returns
    -------
    dict
        ``t_at`` [s]; ``u_inf_mm`` = max|u| [mm], ``p_inf_kpa`` = max|p| [kPa],
        ``eta_min``, ``eta_max`` [1] at ``t_at``; ``T_eq`` [s]: first time level after
        ``t_off`` with ``max_x p < p_eq_tol`` (None if not reached); ``mass_balance_error``
        [m]; ``picard_max_iterations``; ``extrapolated_steps``.
    """
    s = result.series
    par = result.params
    t = s["time"]
    if at is None:
        at = par.source.t_off if math.isfinite(par.source.t_off) else t[-1]
        at = min(at, t[-1])
    n = int(np.argmin(np.abs(t - at)))
    after = (t > par.source.t_off + 1e-9 * par.tau) & (s["max_p"] < par.p_eq_tol)
    t_eq = float(t[np.argmax(after)]) if after.any() else None
    return {
        "t_at": float(t[n]),
        "u_inf_mm": float(s["max_abs_u"][n] * 1e3),
        "p_inf_kpa": float(s["max_abs_p"][n] * 1e-3),
        "eta_min": float(s["eta_min"][n]),
        "eta_max": float(s["eta_max"][n]),
        "T_eq": None if t_eq is None else round(t_eq, 12),
        "mass_balance_error": result.mass_balance_error,
        "picard_max_iterations": int(np.max(s["picard_iterations"])),
        "extrapolated_steps": int(np.sum(s["extrapolated"][1:] > 0)),
    }
