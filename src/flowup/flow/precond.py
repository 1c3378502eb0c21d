"""Block preconditioner for the MAC saddle-point system ``[[A, G], [G^T, 0]]``.

Upper block-triangular form ``P = [[A~, G], [0, -S~]]`` applied from the right:
``z_p = -S~^{-1} r_p``, ``z_u = A~^{-1} (r_u - G z_p)``, with

* ``A~^{-1}``: one symmetric AMG V-cycle per velocity component (the three blocks are
  independent scalar Laplacians with no-slip terms);
* ``S~^{-1} = (G^T W G)^{-1} + c M^{-1}`` (Cahouet-Chabard-like): ``W = diag(A^{-1} 1)``,
  the velocity response to a uniform force, makes ``G^T W G`` the Darcy-scale
  transmissibility of the pore network (long pressure waves); ``c M^{-1}`` covers the
  short waves. ``M`` is the local (SIMPLE) Schur diagonal ``m_i = sum_f w_f^2 / a_ff``
  over the faces of cell ``i`` (``w_f`` the gradient entry of face ``f``: its flux
  weight times its area on anisotropic cells, as in ``G^T W G``; ``mass="local"``):
  1 for a cell in the open on the
  unit grid, as the pressure mass matrix times the viscosity there, but small for a
  cell whose faces sit next to walls (large ``a_ff``: the Shortley-Weller walls of the
  cut cells), where a unit mass overweights the short-wave term (2026-12-24: cut cells
  26 -> 18 iterations at 200^3, docs/flow.md "Solver"). ``mass="identity"`` is
  ``M = I``, the term before, and stays the choice without cut cells (``"auto"``, the
  default), where the local term gains nothing. ``W = diag(A)^{-1}`` (SIMPLE) is available as
  ``schur="simple"``; measured on the benchmark packings it needs about twice as many
  iterations, growing with the domain size (docs/flow.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.linalg.blas import daxpy as _daxpy

try:  # in-place ``y += A x`` (scipy's CSR kernel), see __call__
    from scipy.sparse import _sparsetools
except ImportError:  # pragma: no cover
    _sparsetools = None

from flowup.flow.amg import AMGCycle
from flowup.flow.mac import MacSystem

#: default preconditioner options (see docs/flow.md for the measurements behind them)
PRECOND_DEFAULTS: dict = {
    "schur": "w",  # "w" (diag(A^-1 1)) or "simple" (diag(A)^-1)
    # M in S~^-1 = (G^T W G)^-1 + c M^-1: "local" (the SIMPLE Schur diagonal of each
    # cell), "identity", or "auto": local with cut cells, identity without
    "mass": "auto",
    "mass_coef": None,  # c; None: 0.5 with M = I, 0.25 with the local M
    "w_iterations": 2,  # AMG-preconditioned CG steps for A w = 1 (1-6 give the same count)
    # filter_coarse 0.02: the velocity coarse operators lose ~40 % of their entries
    # (operator complexity 1.52 -> 1.26) and the outer iteration needs no more steps.
    # candidate_steps 1: aggregates carry D^-1 1 instead of constants (small next to the
    # walls, like the smooth velocity modes). With the coarse candidates of flowup.flow.amg
    # 17 instead of 23 iterations at 200^3 (staircase; without the pressure hierarchy's
    # coarse norms: 23) and 30 instead of 43 (cutcell); docs/flow.md "Candidates"
    "velocity_amg": {"method": "sa", "filter_coarse": 0.02, "candidate_steps": 1},
    "pressure_amg": {"method": "sa", "strength": ("classical", {"theta": 0.1})},
    "velocity_cycles": 1,
    "pressure_cycles": 1,
    "velocity_cycle": "V",  # "V" or "W"
    "pressure_cycle": "W",  # W: ~40 % fewer iterations at N >= 140 for +25 % per cycle
    # Gauss-Seidel sweeps (before, after) the coarse correction of the cycles applied in
    # the Krylov iteration. (0, 2): no pre-smoothing, so no residual product per level
    # (the restriction acts on the right-hand side itself), two backward sweeps after;
    # cheaper per cycle than the symmetric (1, 1) and no more iterations (docs/flow.md).
    # W = diag(A^-1 1) is always computed with the symmetric (1, 1) cycle (CG needs it).
    "velocity_sweeps": (0, 2),
    "pressure_sweeps": (0, 2),
    "float32": True,  # hierarchies in float32 (a singular one stays float64: AMGCycle)
    "share_fine": True,  # velocity AMG smooths on the system's float64 blocks (no copy)
    "store_prolongation": False,  # True: keep P in CSR besides R (before issue 13)
}


#: default coefficient ``c`` of each short-wave term (measured, docs/flow.md "Solver")
MASS_COEF: dict = {"local": 0.25, "identity": 0.5}


@dataclass
class BlockPreconditioner:
    """Set-up block preconditioner (see module docstring); call it on a residual."""

    system: MacSystem
    velocity: list[AMGCycle]
    pressure: AMGCycle
    S: sp.csr_matrix | None
    mass_coef: float
    #: per-pressure-unknown short-wave term ``c / m_i`` (None: ``c`` for every cell)
    mass_term: np.ndarray | None = None
    velocity_cycles: int = 1
    pressure_cycles: int = 1
    setup_seconds: float = 0.0
    timings: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)

    @classmethod
    def build(cls, system: MacSystem, log=None, **options) -> BlockPreconditioner:
        opts = {**PRECOND_DEFAULTS, **options}
        unknown = set(opts) - set(PRECOND_DEFAULTS)
        if unknown:
            raise TypeError(f"unknown preconditioner option(s): {sorted(unknown)}")
        dtype = np.float32 if opts["float32"] else np.float64
        vsweeps = _sweeps(opts["velocity_sweeps"], "velocity_sweeps")
        psweeps = _sweeps(opts["pressure_sweeps"], "pressure_sweeps")
        mass = _mass_kind(system, opts["mass"])  # checked before the set-up's work
        coef = MASS_COEF[mass] if opts["mass_coef"] is None else float(opts["mass_coef"])
        t0 = time.perf_counter()
        timings = {}
        vel = []
        for d, a in enumerate(system.A):
            t = time.perf_counter()
            vel.append(AMGCycle.build(a, dtype=dtype, share_fine=bool(opts["share_fine"]),
                                      store_prolongation=bool(opts["store_prolongation"]),
                                      **opts["velocity_amg"]))
            timings[f"velocity_amg_{d}"] = time.perf_counter() - t
            if log is not None:
                log(f"AMG u_{d}: {a.shape[0]} rows, {vel[-1].info['levels']} levels, "
                    f"op. complexity {vel[-1].info['operator_complexity']:.2f}, "
                    f"{timings[f'velocity_amg_{d}']:.2f} s")
        t = time.perf_counter()
        wdiag = []
        for d, a in enumerate(system.A):
            dinv = 1.0 / a.diagonal()
            if opts["schur"] == "simple" or a.shape[0] == 0:
                wdiag.append(dinv)
            elif opts["schur"] == "w":
                w = _pcg(a, np.ones(a.shape[0]), vel[d], int(opts["w_iterations"]))
                # A is an M-matrix, so A^-1 1 >= D^-1 1 entrywise; clip the approximation
                wdiag.append(np.maximum(w, dinv))
            else:
                raise ValueError(f"unknown schur option {opts['schur']!r}")
        W = _flux_weighted(system, np.concatenate(wdiag))
        S = schur_matrix(system, W)
        del W, wdiag
        mass_term = _mass_term(system, coef) if mass == "local" else None
        singular = system.pinned_cells.size > 0
        timings["schur_matrix"] = time.perf_counter() - t
        t = time.perf_counter()
        # periodic mode: S is singular (one pinned cell per component), so AMGCycle keeps
        # its hierarchy in float64
        pre = AMGCycle.build(S, dtype=dtype, singular=singular,
                             store_prolongation=bool(opts["store_prolongation"]),
                             **opts["pressure_amg"])
        pre.cycle = opts["pressure_cycle"]
        pre.presweeps, pre.sweeps = psweeps
        for c in vel:
            c.cycle = opts["velocity_cycle"]
            c.presweeps, c.sweeps = vsweeps
        timings["pressure_amg"] = time.perf_counter() - t
        if log is not None:
            log(f"Schur ({opts['schur']}): {timings['schur_matrix']:.2f} s; AMG p: "
                f"{S.shape[0]} rows, {pre.info['levels']} levels, op. complexity "
                f"{pre.info['operator_complexity']:.2f}, {timings['pressure_amg']:.2f} s")
        S = None  # the hierarchy holds its own (float32) copy; save the memory
        return cls(system=system, velocity=vel, pressure=pre, S=S,
                   mass_coef=coef, mass_term=mass_term,
                   velocity_cycles=int(opts["velocity_cycles"]),
                   pressure_cycles=int(opts["pressure_cycles"]),
                   setup_seconds=time.perf_counter() - t0, timings=timings, options=opts)

    def nbytes(self) -> int:
        """Memory held by the preconditioner (bytes)."""
        m = self.S
        extra = 0 if m is None else m.data.nbytes + m.indices.nbytes + m.indptr.nbytes
        return sum(c.nbytes() for c in self.velocity) + self.pressure.nbytes() + extra

    def _velocity(self, r: np.ndarray, out: np.ndarray) -> None:
        o = 0
        for d, c in enumerate(self.velocity):
            m = self.system.A[d].shape[0]
            if m:
                c(r[o : o + m], cycles=self.velocity_cycles, out=out[o : o + m])
            o += m

    def _schur(self, r: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``S~^{-1} r`` (written to ``out`` if given)."""
        if out is None:
            out = np.empty_like(r, dtype=np.float64)
        sysm = self.system
        if sysm.pinned_cells.size == 0:
            self.pressure(r, cycles=self.pressure_cycles, out=out)
        else:
            # periodic: the hierarchy is built on the singular Schur matrix of all cells
            # (pins included). Apply it to the mean-free residual, then move each
            # component's gauge to its pinned cell and drop the pinned entries.
            keep = sysm.full_to_reduced >= 0
            rf = np.zeros(sysm.full_to_reduced.size)
            rf[keep] = r
            comp = sysm.component
            ncomp = sysm.pinned_cells.size
            cnt = np.bincount(comp, minlength=ncomp)
            rf -= (np.bincount(comp, weights=rf, minlength=ncomp) / cnt)[comp]
            zf = self.pressure(rf, cycles=self.pressure_cycles)
            pin_full = np.flatnonzero(~keep)
            zf -= zf[pin_full][comp]  # pinned cells are ordered by component
            out[:] = zf[keep]
        if self.mass_term is not None:
            out += self.mass_term * r
        elif self.mass_coef:
            y = _daxpy(r, out, a=self.mass_coef)  # out += c r, in place for f64 arrays
            if y is not out:  # pragma: no cover  (f2py made a copy)
                out[...] = y
        return out

    def __call__(self, r: np.ndarray) -> np.ndarray:
        sysm = self.system
        nu, G = sysm.n_u, sysm.G
        out = np.empty_like(r)
        zp = out[nu:]
        self._schur(r[nu:], zp)  # + S~^{-1} r_p for now
        fused = _sparsetools is not None and G.data.dtype == np.float64
        o = 0
        for c, m in zip(self.velocity, sysm.n_u_blocks, strict=True):
            if m:
                # r_u - G z_p = r_u + G S~^{-1} r_p, one block at a time (less memory)
                rd = r[o : o + m].copy()
                if fused:  # rows o..o+m of G, accumulated into rd in place
                    _sparsetools.csr_matvec(m, zp.size, G.indptr[o : o + m + 1], G.indices,
                                            G.data, zp, rd)
                else:  # pragma: no cover
                    rd += G[o : o + m] @ zp
                c(rd, cycles=self.velocity_cycles, out=out[o : o + m])
                del rd
            o += m
        zp *= -1.0
        return out


def _sweeps(value, name: str) -> tuple[int, int]:
    """``(before, after)`` Gauss-Seidel sweeps of a cycle, checked."""
    try:
        before, after = (int(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (before, after), got {value!r}") from None
    if before < 0 or after < 1:
        raise ValueError(f"{name} needs before >= 0 and after >= 1, got {value!r}")
    return before, after


def _mass_kind(system: MacSystem, mass: str) -> str:
    """``"local"`` or ``"identity"`` for a ``mass`` option (``"auto"``: local with cut
    cells)."""
    if mass == "auto":
        return "local" if system.cut_cells else "identity"
    if mass not in MASS_COEF:
        raise ValueError(f"unknown mass option {mass!r}; choose from "
                         f"{['auto', *MASS_COEF]}")
    return mass


def _mass_term(system: MacSystem, coef: float) -> np.ndarray:
    """``c / m_i`` per pressure unknown (the ``mass="local"`` term). The diagonals are
    taken again here rather than kept from the ``W`` loop: that would hold another
    velocity-sized vector through the set-up's peak."""
    dinv = _flux_weighted(system, np.concatenate([1.0 / a.diagonal() for a in system.A]))
    m = local_schur_diagonal(system, dinv)
    keep = system.full_to_reduced >= 0  # periodic mode: drop the pinned cells
    m = m[keep] if not keep.all() else m
    out = np.full(m.size, coef)
    np.divide(coef, m, out=out, where=m > 0)
    return out


def _gradient_squared(w: np.ndarray, aperture: np.ndarray | None,
                      face_area: tuple[float, float, float],
                      blocks: tuple[int, int, int]) -> np.ndarray:
    """``w`` times the squared gradient entry ``(area_d a_f)^2`` of each face (blocks of
    ``blocks`` faces per component), in place; nothing to do on cubes with unit weights."""
    if aperture is not None:
        w *= aperture.astype(np.float64) ** 2
    if any(area != 1.0 for area in face_area):
        w *= np.repeat(np.square(face_area), blocks)
    return w


def _flux_weighted(system: MacSystem, w: np.ndarray) -> np.ndarray:
    """``w`` times the squared gradient entry of each kept face, in place, so that the
    face-by-face Schur matrix is ``G^T diag(w) G``: the aperture of a cut-cell face and
    the face area ``1 / r_d`` of anisotropic cells (:attr:`MacSystem.face_area`)."""
    return _gradient_squared(w, system.aperture, system.face_area, system.n_u_blocks)


def _face_groups(system: MacSystem, W: np.ndarray) -> list[tuple]:
    """(left cells, right cells, weights, block sizes) of the kept faces and, with their
    exact ``g^2 / D``, the eliminated ones (:class:`flowup.flow.mac.Eliminated`)."""
    groups = [(*system.face_cells, W, system.n_u_blocks)]
    el = system.eliminated
    if el is not None and el.diagonal.size:
        w_e = _gradient_squared(1.0 / el.diagonal, el.aperture, system.face_area,
                                el.n_blocks)
        groups.append((*el.face_cells, w_e, el.n_blocks))
    return groups


def local_schur_diagonal(system: MacSystem, W: np.ndarray) -> np.ndarray:
    """Diagonal of ``G^T diag(W) G`` on all active cells (pinned ones included): the sum
    of ``W`` over each cell's faces, eliminated faces with their exact ``a^2 / D``.

    With ``W = a^2 / diag(A)`` it is the local Schur diagonal of the ``mass="local"``
    term: 1 for a cell in the open (six faces with diagonal 6 on the unit grid).

    >>> import numpy as np
    >>> from flowup.flow.mac import assemble
    >>> s = assemble(np.ones((6, 3, 3), dtype=bool), 0)
    >>> W = np.concatenate([1 / a.diagonal() for a in s.A])
    >>> m = local_schur_diagonal(s, W).reshape(6, 3, 3)
    >>> round(float(m[2, 1, 1]), 3), round(float(m[2, 0, 0]), 3)  # centre, duct corner
    (1.0, 0.536)
    """
    n = system.active_cells.size
    diag = np.zeros(n)
    for left, right, w, _ in _face_groups(system, W):
        diag += np.bincount(left[left >= 0], weights=w[left >= 0], minlength=n)
        diag += np.bincount(right[right >= 0], weights=w[right >= 0], minlength=n)
    return diag


def schur_matrix(system: MacSystem, W: np.ndarray) -> sp.csr_matrix:
    """``G^T diag(W) G`` on all active cells (pinned ones included), built face by face
    straight into CSR (a COO detour would need several times the final memory).

    Faces eliminated from the system (:class:`flowup.flow.mac.Eliminated`) enter with
    their exact ``W = a^2 / D``, so the matrix is the same as without elimination."""
    groups = _face_groups(system, W)
    n = system.active_cells.size
    diag = local_schur_diagonal(system, W)
    counts = np.ones(n, dtype=np.int64)
    for left, right, _, _ in groups:
        both = (left >= 0) & (right >= 0)
        counts += np.bincount(left[both], minlength=n) + np.bincount(right[both], minlength=n)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    del counts
    idx_t = np.int32 if indptr[-1] < 2**31 - 1 else np.int64
    indices = np.empty(int(indptr[-1]), dtype=idx_t)
    data = np.empty(int(indptr[-1]))
    pos = indptr[:-1].copy()
    indices[pos] = np.arange(n, dtype=idx_t)
    data[pos] = diag
    pos += 1
    # within one velocity block a cell is the low (high) side of at most one face (kept
    # or eliminated), so the scatter below never sees a repeated row
    for left, right, W_g, blocks in groups:
        o = 0
        for m in blocks:
            sl = slice(o, o + m)
            lo, hi = left[sl], right[sl]
            b = (lo >= 0) & (hi >= 0)
            lo, hi, w = lo[b], hi[b], W_g[sl][b]
            for row, col in ((lo, hi), (hi, lo)):
                at = pos[row]
                indices[at] = col
                data[at] = -w
                pos[row] += 1
            o += m
    S = sp.csr_matrix((data, indices, indptr.astype(idx_t)), shape=(n, n))
    S.sort_indices()
    return S


def _pcg(A: sp.csr_matrix, b: np.ndarray, prec, iters: int) -> np.ndarray:
    """A few steps of preconditioned CG from zero (enough for a diagonal scaling)."""
    x = np.zeros_like(b)
    r = b.copy()
    z = prec(r)
    p = z.copy()
    rz = float(r @ z)
    for _ in range(max(1, iters)):
        q = A @ p
        pq = float(p @ q)
        if pq <= 0:
            break
        alpha = rz / pq
        x += alpha * p
        r -= alpha * q
        z = prec(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x
