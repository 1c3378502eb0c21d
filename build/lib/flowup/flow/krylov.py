"""Krylov solvers with explicit true-residual checks.

Each solver stops only when the *true* relative residual ``||b - A x|| / ||b||`` (computed
in float64 from the current iterate) is below ``tol``; the recurrence estimate merely
decides when to look. The result records the estimates and every true residual
computed, so a solve never claims convergence it did not reach.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.blas import daxpy as _daxpy

Operator = Callable[[np.ndarray], np.ndarray]


@dataclass
class KrylovResult:
    """Outcome of one Krylov solve.

    Attributes
    ----------
    x : numpy.ndarray
        Final iterate.
    iterations : int
        Preconditioned iterations (operator applications, excluding residual checks).
    residual : float
        True relative residual of ``x``.
    converged : bool
        ``residual <= tol``.
    history : list of float
        Relative residual per iteration (recurrence estimate; true values at checks).
    true_history : list of tuple(int, float)
        ``(iteration, true relative residual)`` at every explicit check.
    seconds : float
        Wall time.
    breakdown : str
        Empty, or the reason the iteration stopped early.
    """

    x: np.ndarray
    iterations: int
    residual: float
    converged: bool
    history: list[float] = field(default_factory=list)
    true_history: list[tuple[int, float]] = field(default_factory=list)
    seconds: float = 0.0
    breakdown: str = ""


class _Monitor:
    def __init__(self, log, every: int, name: str, t0: float):
        self.log, self.every, self.name, self.t0 = log, max(1, int(every)), name, t0

    def __call__(self, it: int, res: float, kind: str = "est") -> None:
        if self.log is not None and (it % self.every == 0 or kind == "true"):
            self.log(
                f"{self.name} it {it:5d}  {kind} rel. residual {res:.3e}  "
                f"({time.perf_counter() - self.t0:.1f} s)"
            )


def _axpy(x: np.ndarray, y: np.ndarray, a: float) -> np.ndarray:
    """``y += a x`` in place (BLAS), returning ``y``."""
    return _daxpy(x, y, a=a)


def _dot32(a: np.ndarray, b: np.ndarray, chunk: int = 1 << 18) -> float:
    """``a . b`` for a float32 ``a`` and float64 ``b`` in float64, in chunks (``np.dot``
    would first make a float64 copy of the whole of ``a``)."""
    s = 0.0
    for i in range(0, a.size, chunk):
        s += float(np.dot(a[i : i + chunk].astype(np.float64), b[i : i + chunk]))
    return s


def _true_res(matvec: Operator, b: np.ndarray, x: np.ndarray, bnorm: float):
    r = b - matvec(x)
    return r, float(np.linalg.norm(r)) / bnorm


class _Trace:
    """Bookkeeping the solvers share: start vector and residual, the estimate and
    true-residual histories, the progress monitor and the clock."""

    def __init__(self, matvec: Operator, b: np.ndarray, x0: np.ndarray | None, name: str,
                 log, log_every: int):
        self.t0 = time.perf_counter()
        self.mon = _Monitor(log, log_every, name, self.t0)
        self.matvec, self.b = matvec, b
        self.bnorm = float(np.linalg.norm(b)) or 1.0
        self.x = np.zeros(b.size) if x0 is None else np.array(x0, dtype=np.float64)
        self.r, self.res = (_true_res(matvec, b, self.x, self.bnorm) if x0 is not None
                            else (b.copy(), 1.0))
        self.hist: list[float] = [self.res]
        self.true_hist: list[tuple[int, float]] = [(0, self.res)]

    def estimate(self, it: int, est: float) -> None:
        """Record the recurrence's residual estimate of iteration ``it``."""
        self.hist.append(est)
        self.mon(it, est)

    def check(self, x: np.ndarray, it: int) -> tuple[np.ndarray, float]:
        """True residual of ``x`` (float64), recorded in place of the last estimate."""
        r, res = _true_res(self.matvec, self.b, x, self.bnorm)
        self.true_hist.append((it, res))
        self.hist[-1] = res
        self.mon(it, res, "true")
        return r, res

    def result(self, x: np.ndarray, it: int, res: float, tol: float,
               breakdown: str) -> KrylovResult:
        return KrylovResult(x=x, iterations=it, residual=res, converged=res <= tol,
                            history=self.hist, true_history=self.true_hist,
                            seconds=time.perf_counter() - self.t0, breakdown=breakdown)


def gmres(
    matvec: Operator,
    b: np.ndarray,
    prec: Operator,
    x0: np.ndarray | None = None,
    tol: float = 1e-8,
    restart: int = 20,
    maxiter: int = 500,
    basis_dtype=np.float64,
    log=None,
    log_every: int = 10,
) -> KrylovResult:
    """Restarted right-preconditioned GMRES (classical Gram-Schmidt, twice).

    The preconditioner must be a fixed linear operator (the V-cycles here are); the
    correction ``prec(V y)`` is formed once per cycle, so only the Arnoldi basis is kept
    (``restart + 1`` vectors of ``basis_dtype``). A float32 basis halves the memory; the
    restarts then act as iterative refinement driven by float64 true residuals.
    """
    tr = _Trace(matvec, b, x0, "gmres", log, log_every)
    n, bnorm, x, r, res = b.size, tr.bnorm, tr.x, tr.r, tr.res
    it = 0
    m = max(1, int(restart))
    V = np.empty((m + 1, n), dtype=basis_dtype)
    breakdown = ""
    while res > tol and it < maxiter:
        beta = float(np.linalg.norm(r))
        V[0] = r / beta
        H = np.zeros((m + 1, m))
        cs = np.zeros(m)
        sn = np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = beta
        j_done = 0
        for j in range(m):
            w = matvec(prec(V[j].astype(np.float64)))
            it += 1
            # CGS2: two passes of classical Gram-Schmidt (BLAS-2, one read of the basis each)
            Vj = V[: j + 1]
            h = (Vj @ w.astype(basis_dtype)).astype(np.float64)
            w -= (h.astype(basis_dtype) @ Vj).astype(np.float64)
            h2 = (Vj @ w.astype(basis_dtype)).astype(np.float64)
            w -= (h2.astype(basis_dtype) @ Vj).astype(np.float64)
            h += h2
            hn = float(np.linalg.norm(w))
            H[: j + 1, j] = h
            H[j + 1, j] = hn
            for i in range(j):
                t = cs[i] * H[i, j] + sn[i] * H[i + 1, j]
                H[i + 1, j] = -sn[i] * H[i, j] + cs[i] * H[i + 1, j]
                H[i, j] = t
            denom = np.hypot(H[j, j], H[j + 1, j])
            if denom == 0.0:
                breakdown = "zero Hessenberg column"
                j_done = j
                break
            cs[j], sn[j] = H[j, j] / denom, H[j + 1, j] / denom
            H[j, j] = denom
            H[j + 1, j] = 0.0
            g[j + 1] = -sn[j] * g[j]
            g[j] = cs[j] * g[j]
            est = abs(g[j + 1]) / bnorm
            tr.estimate(it, est)
            j_done = j + 1
            if est <= 0.5 * tol or it >= maxiter:
                break
            if hn == 0.0:  # happy breakdown: exact solution in the space
                break
            V[j + 1] = w / hn
        if j_done == 0:
            break
        y = np.linalg.solve(np.triu(H[:j_done, :j_done]), g[:j_done])
        x += prec((y.astype(basis_dtype) @ V[:j_done]).astype(np.float64))
        r, res = tr.check(x, it)
        if breakdown or not np.isfinite(res):
            break
    return tr.result(x, it, res, tol, breakdown)


def bicgstab(
    matvec: Operator,
    b: np.ndarray,
    prec: Operator,
    x0: np.ndarray | None = None,
    tol: float = 1e-8,
    maxiter: int = 500,
    stall: int = 40,
    log=None,
    log_every: int = 10,
) -> KrylovResult:
    """Right-preconditioned BiCGStab (two preconditioner applications per iteration),
    with a true-residual check whenever the recursive residual says converged. Stops
    early ("stagnation") when the best residual estimate has not halved in ``stall``
    iterations, so a fallback can take over."""
    tr = _Trace(matvec, b, x0, "bicgstab", log, log_every)
    n, bnorm, x, r, res = b.size, tr.bnorm, tr.x, tr.r, tr.res
    it = 0
    breakdown = ""
    best_est, best_it = res, 0
    while res > tol and it < maxiter:
        rhat = r.astype(np.float32)  # any fixed shadow vector will do: half the memory
        rho = alpha = omega = 1.0
        v = np.zeros(n)
        p = np.zeros(n)
        while it < maxiter:
            it += 1
            rho_new = _dot32(rhat, r)
            if rho_new == 0.0:
                breakdown = "rho = 0"
                break
            beta = (rho_new / rho) * (alpha / omega)
            rho = rho_new
            # p = r + beta (p - omega v), in place (memory: the vectors are large)
            p *= beta
            p = _axpy(v, p, -beta * omega)
            p += r
            ph = prec(p)
            v = None  # (memory: the old v goes before the new one is allocated)
            v = matvec(ph)
            rv = _dot32(rhat, v)
            if rv == 0.0:
                breakdown = "rhat . v = 0"
                break
            alpha = rho / rv
            x = _axpy(ph, x, alpha)  # update x now so that ph can go (memory)
            del ph
            r = _axpy(v, r, -alpha)  # r is now s
            sh = prec(r)
            t = matvec(sh)
            tt = float(np.dot(t, t))
            omega = float(np.dot(t, r)) / tt if tt > 0 else 0.0
            x = _axpy(sh, x, omega)
            del sh
            r = _axpy(t, r, -omega)
            del t
            est = float(np.linalg.norm(r)) / bnorm
            tr.estimate(it, est)
            if est < 0.5 * best_est:
                best_est, best_it = est, it
            if est <= 0.5 * tol or omega == 0.0 or not np.isfinite(est):
                break
            if it - best_it >= stall:
                breakdown = f"stagnation (no halving of the residual in {stall} iterations)"
                break
        r, res = tr.check(x, it)
        if breakdown or not np.isfinite(res):
            break
    return tr.result(x, it, res, tol, breakdown)
