"""Lean algebraic-multigrid V-cycles.

Two things in pyamg are slow for these systems: its ``aspreconditioner`` computes two
residual norms per application (an extra fine-level matrix-vector product each), and
its smoothed-aggregation setup spends most of its time in Python-level code (spectral
radius estimates by Arnoldi, and ``scipy.sparse.bsr_array.sum_duplicates``, a Python
loop, in the prolongation smoother). The default ``method="sa"`` therefore builds the
smoothed-aggregation hierarchy here in CSR only, from pyamg's C++ kernels (strength of
connection, standard aggregation): tentative prolongator ``T`` piecewise constant
(near-null space = constants; or, with ``candidate_steps``, piecewise the vector
``D^-1 1``, which the velocity blocks use: their smooth modes vanish at the walls, and
``D^-1 1`` is small where a wall is near; each coarse level's candidate is the vector of
the aggregate norms, which represents the fine one exactly),
``P = (I - 4/3 D_l^{-1} A) T`` with the row-wise
Gershgorin weight ``D_l = sum_j |a_ij|`` (no eigenvalue estimate), ``R = P^T``,
``A_c = R A P``. pyamg's own solvers remain available (``"pyamg-sa"``, ``"rs"``).

The cycle is a small loop that

* runs ``presweeps`` forward Gauss-Seidel sweeps before and ``sweeps`` backward sweeps
  after the coarse-grid correction. The default, one each, makes the cycle a symmetric
  positive definite operator (usable inside CG and MINRES); ``presweeps = 0`` skips the
  pre-smoothing and with it the residual product of every level (the restriction acts
  on the right-hand side itself), which the block preconditioner uses with two sweeps
  after (not symmetric; fine for BiCGStab and GMRES);
* optionally stores every level in float32 (half the memory traffic; the outer Krylov
  iteration and its true-residual checks stay in float64);
* solves the coarsest level with a dense Cholesky factor in float64.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import pyamg
import scipy.linalg as sla
import scipy.sparse as sp
from pyamg import amg_core

#: default smoothed-aggregation options (tuned on the benchmark packings, docs/flow.md)
SA_DEFAULTS: dict = {
    "strength": ("symmetric", {"theta": 0.0}),
    "aggregate": "standard",
    "smooth": ("jacobi", {"omega": 4.0 / 3.0}),
    "improve_candidates": None,
    "max_coarse": 400,
    "max_levels": 25,
    "keep": False,
}


@dataclass
class _Level:
    """One level: its matrix and the restriction ``R = P^T`` (CSR). The prolongation is
    applied as ``R.T`` (a CSC view of the same arrays): no second copy, and the
    column-oriented product is about twice as fast as a CSR ``P`` with its short rows."""

    A: sp.csr_matrix
    R: sp.csr_matrix | None = None
    P_csr: sp.csr_matrix | None = None  # explicit CSR copy of P (legacy option)

    @property
    def P(self) -> sp.csr_matrix | sp.csc_matrix | None:
        if self.P_csr is not None:
            return self.P_csr
        return None if self.R is None else self.R.T


@dataclass
class AMGCycle:
    """A symmetric V-cycle ``M^-1 b`` for an SPD sparse matrix.

    Build with :meth:`build`; apply with :meth:`__call__` (float64 in and out).
    """

    levels: list[_Level]
    coarse_factor: tuple
    dtype: np.dtype
    sweeps: int = 1  # backward sweeps after the coarse correction
    presweeps: int | None = None  # forward sweeps before it (None: same as sweeps)
    cycle: str = "V"
    setup_seconds: float = 0.0
    info: dict = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        A: sp.csr_matrix,
        method: str = "sa",
        dtype=np.float32,
        sweeps: int = 1,
        singular: bool = False,
        share_fine: bool = False,
        store_prolongation: bool = False,
        **options,
    ) -> AMGCycle:
        """Set up the hierarchy.

        Parameters
        ----------
        A : scipy.sparse.csr_matrix
            SPD matrix (float64).
        method : {"sa", "pyamg-sa", "rs", "pairwise"}
            Smoothed aggregation (CSR setup here; options ``strength`` one of
            ``("symmetric", {"theta": t})`` / ``("classical", {"theta": t})``, ``omega``,
            ``max_coarse``, ``max_levels``, ``filter_coarse``: drop coarse-operator
            entries below this fraction of ``sqrt(a_ii a_jj)`` into the diagonal,
            ``candidate_steps``: the near-null-space candidate of the tentative
            prolongator, constants for 0, else that many weighted-Jacobi steps on
            ``A b = 1`` from zero, so ``b = D^-1 1`` for 1, carried to the coarse levels
            as the aggregate norms),
            pyamg's smoothed aggregation, classical
            Ruge-Stuben, or unsmoothed pairwise aggregation (pyamg).
        dtype : numpy dtype
            Storage precision of the hierarchy (float32 or float64).
        sweeps : int
            Gauss-Seidel sweeps before and after the coarse correction.
        singular : bool
            The matrix is only semi-definite (consistent right-hand sides assumed); the
            coarsest level is then solved with a pseudo-inverse, and the hierarchy is
            kept in float64 whatever ``dtype`` says: its coarse levels keep the null space
            (the aggregate-norm candidates), and float32 entries round its small
            eigenvalues into indefinite ones (BiCGStab stagnated at 1e-2 on a periodic
            packing; docs/flow.md "Periodic mode").
        share_fine : bool
            Keep the caller's float64 matrix as the finest level (no float32 copy: less
            memory, somewhat more traffic in the finest smoothing sweeps). The caller must
            not modify it afterwards.
        store_prolongation : bool
            Also keep ``P`` as a CSR matrix (the layout before issue 13: more memory and a
            slower prolongation than the CSC view ``R.T`` used otherwise).
        **options
            Passed to the pyamg constructor (override :data:`SA_DEFAULTS`).
        """
        t0 = time.perf_counter()
        A = sp.csr_matrix(A, dtype=np.float64)
        if singular:
            dtype = np.float64
        if method == "sa":
            mats, info = _sa_setup(A, dtype=dtype, share_fine=share_fine, **options)
            levels = [_Level(A=m[0], R=m[1]) for m in mats]
        else:
            levels, info = _pyamg_levels(A, method, dtype, options)
        if store_prolongation:
            for lv in levels:
                if lv.R is not None:
                    lv.P_csr = lv.R.T.tocsr()
        return cls._finish(levels, dtype, sweeps, t0, info, singular)

    @classmethod
    def _finish(cls, levels, dtype, sweeps, t0, info, singular=False) -> AMGCycle:
        coarse = levels[-1].A.astype(np.float64).toarray()
        factor = None
        if not singular:
            try:
                factor = ("chol", sla.cho_factor(coarse, lower=True))
            except np.linalg.LinAlgError:
                factor = None
        if factor is None:
            factor = ("pinv", np.linalg.pinv(coarse, rcond=1e-10, hermitian=True))
        if len(levels) > 1:
            levels[-1].A = None  # type: ignore[assignment]  # only the dense factor is used
        return cls(levels=levels, coarse_factor=factor, dtype=np.dtype(dtype), sweeps=sweeps,
                   setup_seconds=time.perf_counter() - t0, info=info)

    def nbytes(self) -> int:
        """Memory held by the hierarchy (bytes)."""
        total = 0
        for lv in self.levels:
            for m in (lv.A, lv.R, lv.P_csr):
                if m is not None:
                    total += m.data.nbytes + m.indices.nbytes + m.indptr.nbytes
        total += sum(np.asarray(x).nbytes for x in self.coarse_factor[1]
                     if isinstance(x, np.ndarray)) if self.coarse_factor[0] == "chol" else \
            self.coarse_factor[1].nbytes
        return total

    def _coarse(self, b: np.ndarray) -> np.ndarray:
        kind, f = self.coarse_factor
        b64 = b.astype(np.float64)
        x = sla.cho_solve(f, b64) if kind == "chol" else f @ b64
        return x.astype(self.dtype)

    def _cycle(self, lvl: int, b: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """One cycle on level ``lvl`` from zero; ``x`` (zeros of the level's dtype) may be
        given to receive the result."""
        if lvl == len(self.levels) - 1:
            return self._coarse(b)
        L = self.levels[lvl]
        A = L.A
        n = A.shape[0]
        # a shared float64 finest matrix is smoothed in float64, everything below in dtype
        if x is None:
            x = np.zeros(n, dtype=A.dtype)
        if b.dtype != A.dtype:
            b = b.astype(A.dtype)
        pre = self.sweeps if self.presweeps is None else self.presweeps
        for _ in range(pre):
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, 0, n, 1)
        if pre:
            r = A @ x
            np.subtract(b, r, out=r)
        else:
            r = b
        rc = L.R @ r.astype(L.R.dtype, copy=False)
        del r
        xc = self._cycle(lvl + 1, rc)
        if self.cycle == "W" and lvl + 2 < len(self.levels):
            # second coarse visit on the coarse residual (W-cycle; still symmetric)
            Ac = self.levels[lvl + 1].A
            rc -= Ac @ xc
            xc += self._cycle(lvl + 1, rc)
        del rc
        x += L.P @ xc  # prolongation P = R^T
        del xc
        for _ in range(self.sweeps):
            amg_core.gauss_seidel(A.indptr, A.indices, A.data, x, b, n - 1, -1, -1)
        return x

    def __call__(self, b: np.ndarray, cycles: int = 1, out: np.ndarray | None = None
                 ) -> np.ndarray:
        """``cycles`` cycles from a zero initial guess, in the hierarchy precision; the
        result (float64) is written to ``out`` if given."""
        A = self.levels[0].A
        dt = A.dtype if A is not None else self.dtype
        bb = np.ascontiguousarray(b, dtype=dt)
        direct = (out is not None and out.dtype == dt and out.flags.c_contiguous
                  and A is not None and not np.may_share_memory(out, bb))
        if direct:  # the finest level smooths straight into the caller's array
            out[...] = 0.0
            x = self._cycle(0, bb, out)
        else:
            x = self._cycle(0, bb)
        if cycles > 1 and A is not None:  # (single level: the dense solve is exact)
            for _ in range(cycles - 1):
                r = A @ x
                np.subtract(bb, r, out=r)
                x += self._cycle(0, r)
                del r
        if out is None:
            return x.astype(np.float64)
        if not direct:
            out[...] = x
        return out


def _pyamg_levels(A, method, dtype, options) -> tuple[list[_Level], dict]:
    """Levels of one of pyamg's own hierarchies."""
    if method == "pyamg-sa":
        opts = {**SA_DEFAULTS, **options}
        ml = pyamg.smoothed_aggregation_solver(A, **opts)
    elif method == "pairwise":
        opts = {**SA_DEFAULTS, "smooth": None,
                "aggregate": ("pairwise", {"theta": 0.25, "matchings": 2}), **options}
        ml = pyamg.smoothed_aggregation_solver(A, **opts)
    elif method == "rs":
        opts = {"strength": ("classical", {"theta": 0.25}), "max_coarse": 400,
                "max_levels": 25, "keep": False, **options}
        ml = pyamg.ruge_stuben_solver(A, **opts)
    else:
        raise ValueError(f"unknown AMG method {method!r}")
    levels = []
    for lv in ml.levels:
        a = sp.csr_matrix(lv.A)
        a.sort_indices()
        L = _Level(A=a.astype(dtype, copy=False))
        if hasattr(lv, "P"):
            L.R = sp.csr_matrix(lv.P.T).astype(dtype)  # R = P^T (Galerkin)
        levels.append(L)
    info = {
        "levels": len(ml.levels),
        "operator_complexity": float(ml.operator_complexity()),
        "grid_complexity": float(ml.grid_complexity()),
        "rows": [int(lv.A.shape[0]) for lv in ml.levels],
    }
    del ml
    return levels, info


def _sa_setup(
    A: sp.csr_matrix,
    strength=("symmetric", {"theta": 0.0}),
    omega: float = 4.0 / 3.0,
    max_coarse: int = 400,
    max_levels: int = 25,
    dtype=np.float64,
    share_fine: bool = False,
    filter_coarse: float = 0.0,
    candidate_steps: int = 0,
) -> tuple[list[tuple], dict]:
    """Smoothed-aggregation hierarchy in CSR: ``[(A_0, R_0), ..., (A_L, None)]`` with
    the restrictions ``R = P^T``, stored in ``dtype`` (computed in float64). ``filter_coarse``
    > 0 sparsifies every coarse operator (:func:`_filter`)."""
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.strength import (
        classical_strength_of_connection,
        symmetric_strength_of_connection,
    )

    kind, sopts = strength if isinstance(strength, tuple) else (strength, {})
    mats = []
    a = A
    # near-null-space candidate of the tentative prolongator (constants: classical SA)
    b = np.ones(A.shape[0]) if candidate_steps < 1 else 1.0 / A.diagonal()
    if candidate_steps > 1:
        dinv = b.copy()
        for _ in range(candidate_steps - 1):  # weighted Jacobi on A b = 1
            b += (2.0 / 3.0) * dinv * (1.0 - A @ b)
        del dinv
    while a.shape[0] > max_coarse and len(mats) < max_levels - 1:
        if kind == "symmetric":
            C = symmetric_strength_of_connection(a, **sopts)
        elif kind == "classical":
            C = classical_strength_of_connection(a, **sopts)
        else:
            raise ValueError(f"unsupported strength {kind!r} for method 'sa'")
        agg, _ = standard_aggregation(sp.csr_matrix(C))
        del C
        agg = sp.csr_matrix(agg)
        nagg = agg.shape[1]
        if nagg == 0 or nagg >= a.shape[0]:
            break
        # the coarse candidate: the aggregate norms (T b_c = b), not constants again
        T, b = tentative_prolongator(agg, b)
        absrow = np.add.reduceat(np.abs(a.data), a.indptr[:-1]) if a.nnz else np.zeros(0)
        absrow[np.diff(a.indptr) == 0] = 0.0
        scale = omega / np.where(absrow > 0, absrow, 1.0)
        aT = (a @ T).tocsr()
        aT.data *= np.repeat(scale, np.diff(aT.indptr))  # D_l^-1 A T by row scaling
        P = (T - aT).tocsr()
        del aT, T, agg
        P.sort_indices()
        aP = a @ P
        PT = P.T.tocsr()
        ac = (PT @ aP).tocsr()
        del aP
        ac.sort_indices()
        if filter_coarse > 0:
            ac = _filter(ac, filter_coarse)
        keep_a = a if (share_fine and not mats) else a.astype(dtype, copy=False)
        mats.append((keep_a, PT.astype(dtype, copy=False)))
        del P, PT
        a = ac
    mats.append((a.astype(dtype, copy=False), None))
    nnz0 = mats[0][0].nnz
    info = {
        "levels": len(mats),
        "operator_complexity": float(sum(m[0].nnz for m in mats) / max(nnz0, 1)),
        "grid_complexity": float(sum(m[0].shape[0] for m in mats) / max(A.shape[0], 1)),
        "rows": [int(m[0].shape[0]) for m in mats],
    }
    return mats, info


def tentative_prolongator(aggregates: sp.csr_matrix, candidate: np.ndarray
                          ) -> tuple[sp.csr_matrix, np.ndarray]:
    """Smoothed aggregation's tentative prolongator for one candidate vector.

    ``aggregates`` has one unit entry per aggregated row (row ``i`` in aggregate ``j``);
    ``T`` holds the candidate on each aggregate, scaled to unit column norm, so that
    ``T^T T = I`` and ``T c = candidate`` on the aggregated rows, with ``c`` the returned
    column norms (the candidate on the coarse level).

    >>> agg = sp.csr_matrix(np.array([[1, 0], [1, 0], [0, 1]]))
    >>> T, c = tentative_prolongator(agg, np.array([3.0, 4.0, 2.0]))
    >>> T.toarray(), c
    (array([[0.6, 0. ],
           [0.8, 0. ],
           [0. , 1. ]]), array([5., 2.]))
    """
    cols = aggregates.indices
    vals = np.repeat(np.asarray(candidate, dtype=np.float64), np.diff(aggregates.indptr))
    norms = np.sqrt(np.bincount(cols, weights=vals * vals, minlength=aggregates.shape[1]))
    vals /= norms[cols]
    return sp.csr_matrix((vals, cols, aggregates.indptr), shape=aggregates.shape), norms


def _filter(a: sp.csr_matrix, theta: float) -> sp.csr_matrix:
    """Drop the off-diagonal entries ``|a_ij| < theta sqrt(a_ii a_jj)`` and add them to
    the diagonal: row sums (the constants) are kept, and no row's Gershgorin margin
    shrinks (a dropped negative entry leaves it unchanged, a positive one widens it)."""
    n = a.shape[0]
    rows = np.repeat(np.arange(n, dtype=a.indices.dtype), np.diff(a.indptr))
    cols = a.indices
    d = a.diagonal()
    off = rows != cols
    small = off & (np.abs(a.data) < theta * np.sqrt(np.abs(d[rows] * d[cols])))
    lump = np.bincount(rows[small], weights=a.data[small], minlength=n)
    keep = ~small
    data = a.data[keep].copy()
    r, c = rows[keep], cols[keep]
    diag_at = r == c
    data[diag_at] += lump[r[diag_at]]
    indptr = np.zeros(n + 1, dtype=a.indptr.dtype)
    np.cumsum(np.bincount(r, minlength=n), out=indptr[1:])
    return sp.csr_matrix((data, c, indptr), shape=a.shape)
