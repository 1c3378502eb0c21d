"""Vectorised assembly of the MAC (marker-and-cell) Stokes system on a voxel grid.

Everything here is dimensionless: the grid spacing, the viscosity and the velocity scale
are 1 (the inflow peak velocity, or the body force, is 1). :mod:`flowup.flow.solver`
scales the solution back to SI units, which makes the scaling laws of the paper (§5.3)
hold exactly.

Anisotropic cells (``spacing``, config ``pore.spacing: per-axis``): the length unit is
``h0 = (h_x h_y h_z)^(1/3)`` and the cell edges are ``r_d = h_d / h0`` with
``r_x r_y r_z = 1`` (:func:`spacing_ratios`), so every cell still has volume 1. Each
momentum row is the finite-volume balance over its (unit-volume) control volume: a
coupling to the neighbour along ``e`` (and every ghost/wall coefficient of that
direction, including the sub-voxel ``1/theta``) is multiplied by ``1/r_e^2``, the
gradient of component ``d`` by the face area ``1/r_d``; the continuity row is the flux
balance ``sum_d (1/r_d)(u_right - u_left)``. The matrix stays symmetric, ``G^T`` is
still minus the (volume-weighted) divergence, and for cubes (``r = 1``) everything is
as below. Coordinates below are in cells of the axis concerned.

Grid conventions (shared with :class:`flowup.flow.StokesResult`)
-----------------------------------------------------------------
* Cells ``(i, j, k)`` of the ``(nx, ny, nz)`` array; cell ``(i, j, k)`` occupies
  ``[i, i+1] x [j, j+1] x [k, k+1]`` (in units of the voxel size).
* Pressure lives at cell centres of *active* fluid cells.
* Velocity component ``d`` lives on faces normal to ``d``. Face ``m`` along ``d`` lies at
  coordinate ``m`` and separates cell ``m-1`` (its "left" cell) from cell ``m`` (its
  "right" cell); so cell ``i`` owns faces ``i`` (low side) and ``i+1`` (high side). The
  staggered arrays have ``n_d + 1`` faces along ``d``.
* Inflow mode (``axis`` given): face 0 along ``axis`` is the inlet (Dirichlet inflow),
  face ``n_axis`` the outlet (traction free), all other domain-boundary faces are walls.
* Periodic mode: face 0 and face ``n_d`` coincide (face ``0`` separates cell ``n_d-1``
  from cell 0); the arrays still have ``n_d + 1`` faces with the last a copy of the first.

Discretisation
--------------
Momentum for ``u_d`` at an unknown face: ``-(Laplacian u_d) + (p_right - p_left) = f``
with the 7-point Laplacian. Missing neighbours:

* normal direction (``e == d``): the neighbouring face is a wall face (value 0, exact
  no-penetration), the inlet face (its Dirichlet value goes to the right-hand side), or
  lies beyond the outlet (see below);
* tangential direction (``e != d``): the neighbouring face is not an unknown because a
  wall is in the way. If both cells beside that face are solid (or it lies outside the
  domain) the wall is a plane half a cell away ("full wall"); if only one of them is
  solid the face sits at a staircase corner ("corner"). The ghost value is
  ``-g * u`` so the diagonal gains ``1 + g``: ``g = 1`` is the reflection (wall half a
  cell away), ``g = 0`` puts the zero at the neighbouring face. :data:`WALL_TREATMENTS`
  lists the (full, corner) pairs. The default ``"corner_zero"`` reflects at plane walls
  and uses zero at corners, where the neighbouring face is itself a wall face with
  exactly zero normal velocity; it is chosen by the study in docs/flow.md.

Outlet (traction free, ``-du_n/dn + p = 0`` and ``du_t/dn = 0``): the outlet face is an
unknown whose control volume is the half cell between the last cell centre and the
outlet. Integrating the momentum equation over it, the boundary traction cancels and the
row reads ``(u_out - u_in) - p_last - 1/2 (tangential Laplacian u_out) = 0`` (already
multiplied by 1/2, which keeps the matrix symmetric). Tangential velocities in the last
cell layer get a zero-gradient ghost beyond the outlet.

The assembled system is symmetric, ``[[A, G], [G^T, 0]] [u; p] = [f; g]``, with ``A``
block diagonal (one SPD block per velocity component), ``G`` the gradient (``-G^T`` is the
divergence), ``g`` the divergence of the Dirichlet inflow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.ndimage as ndi
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

#: ghost-coefficient pairs ``(full wall, corner)`` for tangential no-slip, see module doc
WALL_TREATMENTS: dict[str, tuple[float, float]] = {
    "reflect": (1.0, 1.0),  # wall half a cell away everywhere
    "corner_zero": (1.0, 0.0),  # reflection at plane walls, zero at corners (default)
    "corner_half": (1.0, 0.5),  # in between
    "zero": (0.0, 0.0),  # zero at the neighbouring face (first order, for comparison)
}

#: how sub-voxel surface walls enter the viscous rows (:func:`assemble`, docs/flow.md)
SURFACE_SCHEMES: dict[str, str] = {
    "gibou": "Gibou et al. (2002): the diagonal gains 1/theta, nothing else changes "
             "(flow.boundary: subvoxel)",
    "shortley-weller": "the 1/theta diagonal and every coupling scaled by the neighbour "
                       "distances (symmetrised Shortley-Weller; flow.boundary: cutcell)",
}

_IDX = np.int64


class WallSurface(Protocol):
    """Sub-voxel wall positions (e.g. :class:`flowup.flow.subvoxel.SphereSurface`)."""

    def theta(self, d: int, e: int, sign: int, gshape: tuple[int, int, int]) -> np.ndarray:
        """Fractional wall distance from each face node of component ``d`` along
        ``sign * e_e``, an array of shape ``gshape``."""
        ...


@dataclass(frozen=True)
class MacSystem:
    """The assembled dimensionless MAC system and the maps back to the grid.

    Attributes
    ----------
    shape : tuple of int
        Cell-grid shape ``(nx, ny, nz)``.
    axis : int or None
        Flow axis (inflow mode) or None (periodic mode).
    active : numpy.ndarray of bool
        Cells that carry unknowns (fluid cells connected to the outlet in inflow mode),
        and the dead-end cells taken out exactly (:attr:`dead_ends`).
    pressure_cells : numpy.ndarray of int64
        Flat cell index of each pressure unknown (pinned cells excluded).
    pinned_cells : numpy.ndarray of int64
        Flat cell indices whose pressure is fixed to 0 (periodic mode, one per component).
    face_dofs : tuple of numpy.ndarray of int64
        For each component ``d``, the flat index into the staggered face array (shape
        :func:`face_shape`) of each velocity unknown.
    A : tuple of scipy.sparse.csr_matrix
        Velocity blocks (SPD, dimensionless).
    G : scipy.sparse.csr_matrix
        Gradient, ``(n_u, n_p)``.
    rhs : numpy.ndarray
        Right-hand side ``[f; g]``.
    dirichlet : tuple of numpy.ndarray
        ``(faces, values)``: flat indices into the ``axis`` face array of the inlet faces
        and their Dirichlet velocities (empty in periodic mode).
    row_weight : tuple of numpy.ndarray
        Control-volume weight of each velocity row (1, or 1/2 on outlet faces).
    active_cells : numpy.ndarray of int64
        Flat cell index of every active cell ("full" pressure numbering, pinned included).
    face_cells : tuple of numpy.ndarray of int64
        ``(left, right)``: for every velocity unknown (blocks concatenated) the full-numbering
        index of the cell on its low/high side, -1 where there is none (outlet faces).
    full_to_reduced : numpy.ndarray of int64
        Pressure-unknown index of each full-numbering cell, -1 for pinned cells.
    component : numpy.ndarray of int64
        Connected-component label (0-based) of each full-numbering cell.
    aperture : numpy.ndarray of float32 or None
        Cut-cell continuity (:mod:`flowup.flow.cutcell`): the fluid area fraction of each
        velocity unknown's face (blocks concatenated), which weights its column of the
        divergence and its row of the gradient; None: every face that carries an unknown
        has weight 1 (no cut cells, or cut cells with ``face_weights = "midpoint"``).
    cut_cells : bool
        The system was assembled with cut-cell ``apertures`` (connectivity through open
        faces, Shortley-Weller walls by default); :attr:`aperture` may still be None.
    face_area : tuple of 3 float
        Face area ``1 / r_d`` of each component's faces (1 on cubes): with the aperture,
        the magnitude of every gradient entry of a face of component ``d``.
    eliminated : Eliminated or None
        Velocity unknowns taken out of the linear system exactly
        (:class:`Eliminated`); None: none.
    dead_ends : DeadEnds or None
        Flux-free cells and their faces taken out of the linear system exactly
        (:class:`DeadEnds`; they stay in ``active``); None: none.
    """

    shape: tuple[int, int, int]
    axis: int | None
    active: np.ndarray
    pressure_cells: np.ndarray
    pinned_cells: np.ndarray
    face_dofs: tuple[np.ndarray, np.ndarray, np.ndarray]
    A: tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]
    G: sp.csr_matrix
    rhs: np.ndarray
    dirichlet: tuple[np.ndarray, np.ndarray]
    row_weight: tuple[np.ndarray, np.ndarray, np.ndarray]
    active_cells: np.ndarray
    face_cells: tuple[np.ndarray, np.ndarray]
    full_to_reduced: np.ndarray
    component: np.ndarray
    aperture: np.ndarray | None = None
    eliminated: Eliminated | None = None
    dead_ends: DeadEnds | None = None
    cut_cells: bool = False
    face_area: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @property
    def n_u_blocks(self) -> tuple[int, int, int]:
        return tuple(int(a.shape[0]) for a in self.A)  # type: ignore[return-value]

    @property
    def n_u(self) -> int:
        return int(sum(self.n_u_blocks))

    @property
    def n_p(self) -> int:
        return int(self.G.shape[1])

    @property
    def n(self) -> int:
        return self.n_u + self.n_p

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """Apply the full saddle-point matrix to ``x = [u; p]``."""
        nu = self.n_u
        u, p = x[:nu], x[nu:]
        out = np.empty_like(x)
        o = 0
        for a in self.A:
            m = a.shape[0]
            out[o : o + m] = a @ u[o : o + m]
            o += m
        out[:nu] += self.G @ p
        out[nu:] = self.G.T @ u
        if self.eliminated is not None:
            out[nu:] -= self.eliminated.conductance(p)
        return out

    @property
    def pressure_block(self) -> sp.csr_matrix | None:
        """The pressure-pressure block ``-G_e^T D_e^-1 G_e`` that the eliminated unknowns
        leave behind (:class:`Eliminated`), ``(n_p, n_p)``; None: zero. Built on demand
        (the iteration applies it as :meth:`Eliminated.conductance`)."""
        el = self.eliminated
        if el is None:
            return None
        return (-(el.gradient.T @ (sp.diags(1.0 / el.diagonal) @ el.gradient))).tocsr()

    def component_labels(self) -> np.ndarray:
        """Component label (1-based, 0 off ``active``) of every active cell, as a grid:
        the cells with unknowns carry :attr:`component`, a dead-end cell
        (:class:`DeadEnds`) that of the cell across its face (an outlet face has none:
        inflow mode, a single component 0)."""
        lab = np.zeros(self.active.size, dtype=np.int64)
        lab[self.active_cells] = self.component.astype(np.int64) + 1
        de = self.dead_ends
        if de is not None:
            for sl in de.layers():
                o = de.other[sl]
                lab[de.cells[sl]] = np.where(o >= 0, lab[np.maximum(o, 0)], 1)
        return lab.reshape(self.active.shape)

    def to_csr(self) -> sp.csr_matrix:
        """The full saddle-point matrix (for direct solves of small systems)."""
        a = sp.block_diag(self.A, format="csr")
        return sp.bmat([[a, self.G], [self.G.T, self.pressure_block]], format="csr")


@dataclass(frozen=True)
class Eliminated:
    """Velocity unknowns that :func:`assemble` takes out of the linear system exactly.

    A velocity unknown whose row of the viscous operator holds its diagonal alone, and
    whose column no other row refers to, obeys ``D u + g^T p = f`` by itself. With
    sub-voxel walls these are the face nodes inside a sphere whose face is partly open
    (cut-cell continuity: 13 % of the velocity unknowns at 200^3 on the paper-size
    packing, 24 % at 100^3); on staircase walls, faces of one-cell pockets. Substituting
    ``u = (f - g^T p) / D`` into continuity is exact: the pressure block gains
    ``-G_e^T D^-1 G_e`` (:attr:`MacSystem.pressure_block`) and the continuity right-hand
    side ``-G_e^T D^-1 f_e``, and the solver carries fewer unknowns. :func:`unpack` puts
    the eliminated velocities back.

    >>> fluid = np.zeros((3, 3, 3), dtype=bool)
    >>> fluid[:, 1, 1] = True  # a duct along x ...
    >>> fluid[1, 2, 1] = True  # ... with a one-cell pocket whose face touches no other face
    >>> s = assemble(fluid, 0, eliminate_dead_ends=False)  # (else a DeadEnds cell)
    >>> s.eliminated.n_blocks, s.n_u, s.n_p
    ((0, 1, 0), 3, 4)

    Attributes
    ----------
    face_dofs : tuple of 3 numpy.ndarray
        Flat staggered-face index of each eliminated unknown, per component (as
        :attr:`MacSystem.face_dofs`).
    diagonal : numpy.ndarray
        Its row's only entry ``D`` (blocks concatenated).
    rhs : numpy.ndarray
        Its row's right-hand side in the assembled problem (inflow terms; 0 when periodic).
    force : numpy.ndarray
        Its row's right-hand side per unit body force along its own component (the row
        weight times the aperture; :func:`periodic_rhs`).
    aperture : numpy.ndarray or None
        Its face's aperture (cut-cell continuity), None: 1.
    gradient : scipy.sparse.csr_matrix
        Its rows of the gradient, ``(n_e, n_p)``.
    face_cells : tuple of numpy.ndarray
        As :attr:`MacSystem.face_cells`, for the eliminated faces (the preconditioner's
        Schur matrix keeps them as the conductances ``a^2 / D``).
    """

    face_dofs: tuple[np.ndarray, np.ndarray, np.ndarray]
    diagonal: np.ndarray
    rhs: np.ndarray
    force: np.ndarray
    aperture: np.ndarray | None
    gradient: sp.csr_matrix
    face_cells: tuple[np.ndarray, np.ndarray]

    @property
    def n_blocks(self) -> tuple[int, int, int]:
        return tuple(int(f.size) for f in self.face_dofs)  # type: ignore[return-value]

    def velocity(self, p: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """``u_e = (f_e - G_e p) / D`` for the pressure unknowns ``p`` and row values
        ``rhs`` (:attr:`rhs`, or the body-force rows of :meth:`force_rhs`)."""
        return (rhs - self.gradient @ p) / self.diagonal

    def conductance(self, p: np.ndarray) -> np.ndarray:
        """``G_e^T D^-1 G_e p``: the flux the eliminated faces carry out of each cell
        under the pressure ``p`` (minus the pressure block applied to ``p``)."""
        return self.gradient.T @ ((self.gradient @ p) / self.diagonal)

    def force_rhs(self, direction: int) -> np.ndarray:
        """The rows' right-hand side for a unit body force along ``direction``."""
        out = np.zeros(self.diagonal.size)
        o = int(sum(self.n_blocks[:direction]))
        m = self.n_blocks[direction]
        out[o : o + m] = self.force[o : o + m]
        return out


@dataclass(frozen=True)
class DeadEnds:
    """Flux-free cells that :func:`assemble` takes out of the linear system exactly.

    A cell whose only velocity face is one face (:func:`dead_end_cells`) forces that
    face's velocity to zero by its continuity row; the face's momentum row then fixes the
    cell's pressure from the rest of the solution. Neither enters any other equation
    (the zero velocity drops out of its neighbours' rows), so the cell and the face leave
    the system, layer after layer, and the solution of the remaining system is that of
    the full one. :func:`unpack` recovers the pressure of the removed cells (last layer
    first, so each face's other cell is known) and leaves their faces at zero. Unlike
    the pore stage's ``dead_ends: remove`` (which changes the geometry), the solution does
    not change. On the cut-cell packing at 200^3 this takes 0.35 M of 3.8 M cells (9 %;
    staircase: 1.5 %; docs/flow.md "Dead ends are eliminated").

    >>> fluid = np.zeros((4, 3, 3), dtype=bool)
    >>> fluid[:, 1, 1] = True  # a duct along x ...
    >>> fluid[1, 2, 1] = fluid[1, 2, 2] = True  # ... with a two-cell side branch
    >>> s = assemble(fluid, 0)
    >>> s.n_p, s.dead_ends.cells.size, s.dead_ends.layer.tolist()
    (4, 2, [1, 0])

    Attributes
    ----------
    cells : numpy.ndarray of int64
        Flat index of each removed cell, in the order of recovery (the last layer first).
    faces : numpy.ndarray of int64
        Flat index of its face in the staggered array of component ``block``.
    block : numpy.ndarray of int8
        The face's velocity component.
    layer : numpy.ndarray of int16
        The peeling layer of :func:`dead_end_cells`.
    other : numpy.ndarray of int64
        Flat index of the face's other cell, -1 where there is none (an outlet face).
    gradient : tuple of 2 numpy.ndarray
        The face's gradient entries ``(own, other)`` (its row of ``G``).
    rows : scipy.sparse.csr_matrix
        The face's viscous row over :attr:`columns`, the unknowns it couples to.
    columns : numpy.ndarray of int64
        Those unknowns as ``offset_d + flat face index`` over the three staggered arrays
        (``offset_d`` the sizes of the arrays before ``d``).
    rhs, force : numpy.ndarray
        The row's right-hand side (inflow terms) and its right-hand side per unit body
        force along its own component (:func:`periodic_rhs`).
    """

    cells: np.ndarray
    faces: np.ndarray
    block: np.ndarray
    layer: np.ndarray
    other: np.ndarray
    gradient: tuple[np.ndarray, np.ndarray]
    rows: sp.csr_matrix
    columns: np.ndarray
    rhs: np.ndarray
    force: np.ndarray

    def layers(self):
        """Slices of the recovery order, one per peeling layer (the last layer first):
        within one, every face's other cell is kept or in an earlier slice."""
        start = 0
        for stop in [*(np.flatnonzero(np.diff(self.layer)) + 1).tolist(), self.cells.size]:
            yield slice(start, stop)
            start = stop

    def pressure(self, p: np.ndarray, u_columns: np.ndarray,
                 direction: int | None = None) -> np.ndarray:
        """``p`` (flat over all cells) with the removed cells' pressures filled in, from
        the unknowns' values at :attr:`columns` (interstitial, not superficial) and, in
        periodic mode, the body-force ``direction``."""
        if direction is None:
            b = self.rhs
        else:
            b = np.where(self.block == direction, self.force, 0.0)
        r = b - self.rows @ u_columns
        p = p.copy()
        own, oth = self.gradient
        for sl in self.layers():
            o = self.other[sl]
            known = np.where(o >= 0, p[np.maximum(o, 0)], 0.0)
            p[self.cells[sl]] = (r[sl] - oth[sl] * known) / own[sl]
        return p


def _decoupled(a: sp.csr_matrix, removed: np.ndarray | None = None) -> np.ndarray:
    """Rows of a velocity block that hold their diagonal alone and whose column no other
    row refers to: unknowns that :func:`assemble` solves for from the pressure. With
    ``removed`` rows (and columns) left out first (the dead-end faces of
    :class:`DeadEnds`, whose velocity is zero)."""
    m = a.shape[0]
    nnz = np.diff(a.indptr)
    refs = np.bincount(a.indices, minlength=m)
    first = a.indices[np.minimum(a.indptr[:-1], max(a.indices.size - 1, 0))]
    out = (nnz == 1) & (refs == 1) & (first == np.arange(m))
    if removed is None or not removed.any():
        return out
    # only the neighbours of the removed rows lose couplings (the pattern is symmetric)
    cand = _distinct(a.indices[_row_entries(a, np.flatnonzero(removed))], m)
    cand = cand[~removed[cand]]
    pos = _row_entries(a, cand)
    row = np.repeat(np.arange(cand.size), nnz[cand])
    cols = a.indices[pos]
    coupled = (cols != cand[row]) & ~removed[cols]
    out[cand[np.bincount(row[coupled], minlength=cand.size) == 0]] = True
    return out & ~removed


def _distinct(index: np.ndarray, size: int) -> np.ndarray:
    """``np.unique(index)`` for indices in ``0 .. size-1``, by a mask (no sort).

    >>> _distinct(np.array([5, 1, 5, 3]), 8).tolist()
    [1, 3, 5]
    """
    mark = np.zeros(size, dtype=bool)
    mark[index] = True
    return np.flatnonzero(mark)


def _row_entries(a: sp.csr_matrix, rows: np.ndarray) -> np.ndarray:
    """Positions in ``a.indices`` / ``a.data`` of the entries of ``rows`` (in order)."""
    lens = (a.indptr[rows + 1] - a.indptr[rows]).astype(np.int64)
    starts = a.indptr[rows].astype(np.int64) - (np.cumsum(lens) - lens)
    return np.repeat(starts, lens) + np.arange(int(lens.sum()), dtype=np.int64)


def _kept_block(a: sp.csr_matrix, keep: np.ndarray, columns: bool = False,
                ) -> sp.csr_matrix:
    """``a[keep][:, keep]`` without scipy's fancy indexing (a fifth of the time). When
    only decoupled rows go (``columns`` False), no kept row refers to a dropped column,
    so dropping the rows' entries is enough; ``columns``: the kept rows' entries in the
    dropped columns go as well. The columns are renumbered by a monotone map, which
    keeps their order."""
    nnz = np.diff(a.indptr)
    entries = np.repeat(keep, nnz)
    if columns:
        entries &= keep[a.indices]
        # entries per kept row (every row holds its diagonal, so no segment is empty)
        nnz = np.add.reduceat(entries.view(np.uint8), a.indptr[:-1], dtype=a.indptr.dtype)
    renumber = (np.cumsum(keep) - 1).astype(a.indices.dtype)
    indptr = np.zeros(int(keep.sum()) + 1, dtype=a.indptr.dtype)
    np.cumsum(nnz[keep], out=indptr[1:])
    out = sp.csr_matrix((a.data[entries], renumber[a.indices[entries]], indptr),
                        shape=(indptr.size - 1, indptr.size - 1))
    out.has_sorted_indices = a.has_sorted_indices
    return out


def face_shape(shape: tuple[int, int, int], d: int) -> tuple[int, int, int]:
    """Shape of the staggered array of component ``d``: ``n_d + 1`` faces along ``d``."""
    s = list(shape)
    s[d] += 1
    return tuple(s)  # type: ignore[return-value]


def _shift(arr: np.ndarray, axis: int, s: int, fill, periodic: bool) -> np.ndarray:
    """``out[idx] = arr[idx + s*e_axis]`` (wrapped when periodic, else ``fill`` outside)."""
    if periodic:
        return np.roll(arr, -s, axis=axis)
    out = np.empty_like(arr)
    n = arr.shape[axis]
    src = [slice(None)] * arr.ndim
    dst = [slice(None)] * arr.ndim
    edge = [slice(None)] * arr.ndim
    if s > 0:
        src[axis], dst[axis], edge[axis] = slice(s, n), slice(0, n - s), slice(n - s, n)
    else:
        src[axis], dst[axis], edge[axis] = slice(0, n + s), slice(-s, n), slice(0, -s)
    out[tuple(dst)] = arr[tuple(src)]
    out[tuple(edge)] = fill
    return out


def periodic_labels(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Face-connected components of ``mask`` on the 3-periodic grid (labels 1..n, 0 off)."""
    lab, n = ndi.label(mask)
    if n == 0:
        return lab, 0
    rows, cols = [], []
    for d in range(3):
        lo = np.take(lab, 0, axis=d)
        hi = np.take(lab, -1, axis=d)
        both = (lo > 0) & (hi > 0)
        rows.append(lo[both])
        cols.append(hi[both])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    g = sp.coo_matrix((np.ones(r.size), (r - 1, c - 1)), shape=(n, n))
    m, comp = connected_components(g, directed=False)
    relabel = np.concatenate([[0], comp + 1])
    return relabel[lab], int(m)


def wrapping(fluid: np.ndarray, apertures=None) -> np.ndarray:
    """Fluid cells of the periodic cell whose component wraps around the period.

    A component of the periodic medium that does not wrap around (along any axis) is a
    closed pore, bounded in the periodic continuation: under a uniform body force its
    exact solution is rest (``u = 0``, the pressure balances the force), so it carries
    no unknowns. Leaving such pores out is exact, and keeps the small ones (an isolated
    cell: a zero row of the Schur matrix; a few cells across a face of the cell: a
    singular block that AMG coarsens to a zero diagonal) out of the solver. With cut-cell
    ``apertures`` (:func:`aperture_labels`) cells connect through open faces only.
    :func:`wrapping_components` labels them.

    >>> fluid = np.zeros((4, 4, 4), dtype=bool)
    >>> fluid[:, 0, 0] = True      # a channel along x, closed on itself by the period
    >>> fluid[0, 2, 2] = fluid[3, 2, 2] = True  # a closed pore across the x face
    >>> int(wrapping(fluid).sum())
    4
    """
    return wrapping_components(fluid, apertures)[0] > 0


def wrapping_components(fluid: np.ndarray, apertures=None) -> tuple[np.ndarray, int]:
    """Periodic components of ``fluid`` that wrap around the cell: labels 1..m, 0 elsewhere
    (closed pores included), and m.

    The pieces of the fluid inside the cell (components without the periodic links) are
    joined across the cell faces with the shift of the crossing (+-1 period along that
    axis); a component wraps iff two chains between two of its pieces differ in shift.
    ``apertures``: as in :func:`wrapping`.
    """
    fluid = np.asarray(fluid, dtype=bool)
    # the pieces inside the cell; the face-0 apertures are the periodic links, used below
    lab, n = ndi.label(fluid) if apertures is None else aperture_labels(fluid, apertures)
    # links across the faces: piece at index n_d - 1 -> piece at index 0, shift +e_d
    nbrs: dict[int, list[tuple[int, np.ndarray]]] = {}
    for d in range(3):
        hi, lo = np.take(lab, -1, axis=d), np.take(lab, 0, axis=d)
        link = (lo > 0) & (hi > 0)
        if apertures is not None:
            link &= np.take(np.asarray(apertures[d]), 0, axis=d) > 0
        step = np.zeros(3, dtype=np.int64)
        step[d] = 1
        for a, b in np.unique(np.stack([hi[link], lo[link]], axis=1), axis=0).tolist():
            nbrs.setdefault(a, []).append((b, step))
            nbrs.setdefault(b, []).append((a, -step))
    # breadth-first offsets of the pieces; a link that disagrees closes a wrapping loop
    offset = np.zeros((n + 1, 3), dtype=np.int64)
    seen = np.zeros(n + 1, dtype=bool)
    group = np.zeros(n + 1, dtype=np.int64)
    m = 0
    for start in nbrs:
        if seen[start]:
            continue
        seen[start] = True
        members, queue, loop = [start], [start], False
        while queue:
            a = queue.pop()
            for b, sft in nbrs[a]:
                if not seen[b]:
                    seen[b] = True
                    offset[b] = offset[a] + sft
                    members.append(b)
                    queue.append(b)
                elif np.any(offset[b] != offset[a] + sft):
                    loop = True
        if loop:
            m += 1
            group[members] = m
    return group[lab], m


def outlet_connected(fluid: np.ndarray, axis: int, apertures=None) -> np.ndarray:
    """Fluid cells face-connected to a fluid cell of the outlet layer (last along ``axis``);
    with cut-cell ``apertures`` (:func:`aperture_labels`) through open faces only, and to
    an outlet-layer cell whose outlet face is open: a cell there with a closed outlet face
    and no open face to the rest carries no velocity unknown, so keeping it would leave
    an empty pressure row (a singular system)."""
    if apertures is None:
        lab, n = ndi.label(fluid)
    else:
        lab, n = aperture_labels(fluid, apertures)
    if n == 0:
        return np.zeros_like(fluid, dtype=bool)
    last = np.take(lab, -1, axis=axis)
    if apertures is not None:
        last = last[np.take(np.asarray(apertures[axis]), -1, axis=axis) > 0]
    out_labels = np.unique(last)
    out_labels = out_labels[out_labels > 0]
    keep = np.zeros(n + 1, dtype=bool)
    keep[out_labels] = True
    return keep[lab]


def aperture_labels(mask: np.ndarray, apertures) -> tuple[np.ndarray, int]:
    """Components of ``mask`` connected through interior faces of positive aperture.

    ``apertures[d]`` holds the faces of component ``d``, face ``m`` between cells ``m-1``
    and ``m`` along ``d``; only the interior faces ``m = 1 .. n_d - 1`` are read, so both
    the inflow layout (``n_d + 1`` faces) and the periodic one (``n_d``, face 0 the
    periodic link: :func:`wrapping_components` joins across it) fit. Labels 1..n, 0 off
    ``mask``.
    """
    shape = mask.shape
    # the graph over the mask cells only (numbered 0..m-1): half the nodes of the grid
    # on a packing, and connected_components' labels are then the components themselves
    cells = np.flatnonzero(mask.reshape(-1))
    idx = np.int32 if cells.size < 2**31 - 1 else np.int64
    node = np.full(mask.size, -1, dtype=idx)
    node[cells] = np.arange(cells.size, dtype=idx)
    node = node.reshape(shape)
    # each cell's link to its upper neighbour along d (-1: none) is entry d of its row:
    # the CSR arrays directly, without the COO sort (half the time at 200^3)
    upper = np.full((cells.size, 3), -1, dtype=idx)
    for d in range(3):
        nd = shape[d]
        lo = _take(node, d, 0, nd - 1)
        hi = _take(node, d, 1, nd)
        ok = (_take(np.asarray(apertures[d]), d, 1, nd) > 0) & (lo >= 0) & (hi >= 0)
        upper[lo[ok], d] = hi[ok]
    del node
    linked = upper >= 0
    indptr = np.zeros(cells.size + 1, dtype=idx)
    np.cumsum(linked.sum(axis=1, dtype=idx), out=indptr[1:])
    indices = upper[linked]
    del upper, linked
    # float64 data (csgraph converts to it anyway); weak components of the one-way
    # links are the undirected components, without the symmetrised copy
    g = sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(cells.size,) * 2)
    del indices, indptr
    n, comp = connected_components(g, directed=True, connection="weak")
    out = np.zeros(mask.size, dtype=np.int64)
    out[cells] = comp + 1
    return out.reshape(shape), int(n)


def _face_dofs(act: np.ndarray, d: int, axis: int | None, apertures=None,
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Activity of the cells on the low ("left") and high ("right") side of each face of
    component ``d`` and the faces that carry a velocity unknown (both sides active, open
    aperture, not the inlet or a lateral wall), arrays of the distinct-face shape."""
    nd = act.shape[d]
    if axis is None:
        right = act
        left = np.roll(act, 1, axis=d)
    else:
        pad_lo = np.zeros_like(act[_sl(d, 0, 1)])
        if d == axis:
            # beyond the outlet: a copy of the last layer, so that outlet faces see only
            # the cells beside their own half control volume
            ext = np.concatenate([pad_lo, act, act[_sl(d, nd - 1, nd)]], axis=d)
        else:
            ext = np.concatenate([pad_lo, act, pad_lo], axis=d)
        left = ext[_sl(d, 0, nd + 1)]
        right = ext[_sl(d, 1, nd + 2)]
    dof = left & right
    if apertures is not None:
        if apertures[d].shape != dof.shape:
            raise ValueError(f"apertures[{d}] has shape {apertures[d].shape}, "
                             f"need {dof.shape}")
        dof &= apertures[d] > 0
    if axis is not None:
        dof[_sl(d, 0, 1)] = False  # inlet (Dirichlet) or lateral wall
        if d != axis:
            dof[_sl(d, nd, nd + 1)] = False  # lateral wall; for d == axis: outlet
    return left, right, dof


def _cell_faces(dof: np.ndarray, d: int, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """``dof`` of each cell's low face and high face along ``d`` (arrays of the cell
    shape; views where possible)."""
    if periodic:
        return dof, np.roll(dof, -1, axis=d)
    nd = dof.shape[d] - 1
    return dof[_sl(d, 0, nd)], dof[_sl(d, 1, nd + 1)]


@dataclass(frozen=True)
class DeadFaces:
    """The faces of one velocity component that :func:`dead_end_cells` removed."""

    index: np.ndarray  #: flat index into the distinct-face array, ascending
    layer: np.ndarray  #: peeling layer of each (int16)
    high: np.ndarray  #: True where its cell is the face's high ("right") cell

    def __repr__(self) -> str:
        return (f"DeadFaces(index={self.index.tolist()}, layer={self.layer.tolist()}, "
                f"high={self.high.tolist()})")


def dead_end_cells(active: np.ndarray, axis: int | None, apertures=None,
                   roots: np.ndarray | None = None,
                   ) -> tuple[np.ndarray, tuple[DeadFaces, DeadFaces, DeadFaces]]:
    """Active cells that carry no flux: a cell whose only velocity face is one face
    (a dead end), then the cells that become dead ends once those are gone, and so on.

    Continuity of a cell with a single open face forces that face's velocity to zero,
    whatever the rest of the solution; its pressure then follows from that face's
    momentum row. So the cell and the face leave the linear system exactly
    (:class:`DeadEnds`), and peeling layer after layer removes whole flux-free branches.
    The inlet layer (inflow mode), whose continuity carries the inflow, is never removed,
    nor are the ``roots`` (the pinned cells of periodic mode). Faces and cells as in
    :func:`assemble` (``apertures``: cut-cell faces, open where positive).

    Returns
    -------
    dead : numpy.ndarray of bool
        The flux-free cells.
    faces : tuple of 3 DeadFaces
        For each velocity component, the faces that left with them: flat indices into
        the distinct-face array (ascending), the peeling layer (0, 1, ...) of each, and
        whether its cell is the face's high ("right") cell.

    >>> active = np.zeros((4, 3, 3), dtype=bool)
    >>> active[:, 1, 1] = True          # a duct along x ...
    >>> active[1, 2, 1] = True          # ... with a one-cell side pocket
    >>> dead, faces = dead_end_cells(active, 0)
    >>> np.argwhere(dead).tolist(), faces[1]
    ([[1, 2, 1]], DeadFaces(index=[19], layer=[0], high=[True]))
    """
    active = np.asarray(active, dtype=bool)
    shape = active.shape
    periodic = axis is None
    skip = [periodic and shape[d] == 1 for d in range(3)]  # a face onto its own cell
    dof = [_face_dofs(active, d, axis, apertures)[2] for d in range(3)]
    count = np.zeros(shape, dtype=np.int8)  # velocity faces of each cell
    for d in range(3):
        if not skip[d]:
            low, high = _cell_faces(dof[d], d, periodic)
            count += low
            count += high
    keep = np.zeros(shape, dtype=bool) if roots is None else np.asarray(roots, bool).copy()
    if not periodic:
        keep[_sl(axis, 0, 1)] = True
    found_faces: list[list[tuple[np.ndarray, int, np.ndarray]]] = [[], [], []]
    live = active.copy()
    flat_live, flat_count, flat_keep = live.reshape(-1), count.reshape(-1), keep.reshape(-1)
    flat_dof = [f.reshape(-1) for f in dof]
    cand = np.flatnonzero(flat_live & (flat_count == 1) & ~flat_keep)
    del count
    k = 0
    # each layer works on the candidates only: the cells whose face count just fell to 1
    while cand.size and k < np.iinfo(np.int16).max:
        ijk = np.unravel_index(cand, shape)
        found = np.zeros(cand.size, dtype=bool)
        comp = np.zeros(cand.size, dtype=np.int8)
        face = np.zeros(cand.size, dtype=np.int64)
        high = np.zeros(cand.size, dtype=bool)  # the cell is the face's high cell
        other = np.full(cand.size, -1, dtype=np.int64)
        for d in range(3):
            if skip[d]:
                continue
            nd = shape[d]
            fshape = dof[d].shape
            for step in (0, 1):  # the low face (index i) and the high face (i + 1)
                idx = list(ijk)
                fi = ijk[d] + step
                nb = ijk[d] + (1 if step else -1)  # the cell across that face
                if periodic:
                    fi, nb = np.mod(fi, nd), np.mod(nb, nd)
                    has_nb = np.ones(cand.size, dtype=bool)
                else:
                    has_nb = (nb >= 0) & (nb < nd)
                    fi = np.minimum(fi, fshape[d] - 1)
                idx[d] = fi
                at = np.ravel_multi_index(tuple(idx), fshape)
                hit = flat_dof[d][at] & ~found
                found |= hit
                comp[hit], face[hit], high[hit] = d, at[hit], step == 0
                idx[d] = np.where(has_nb, nb, 0)
                across = np.ravel_multi_index(tuple(idx), shape)
                other[hit] = np.where(has_nb[hit], across[hit], -1)
        # a face that is the only face of both its cells would leave the pair's pressure
        # undetermined (an isolated flux-free pair): keep both
        key = comp.astype(np.int64) * (1 << 40) + face
        _, inverse, n_use = np.unique(key, return_inverse=True, return_counts=True)
        clash = n_use[inverse.reshape(-1)] > 1
        if clash.any():
            flat_keep[cand[clash]] = True
            cand, comp, face, high, other = (a[~clash] for a in (cand, comp, face, high,
                                                                  other))
        for d in range(3):
            m = comp == d
            flat_dof[d][face[m]] = False
            found_faces[d].append((face[m], k, high[m]))
        flat_live[cand] = False
        nbrs = other[other >= 0]
        np.subtract.at(flat_count, nbrs, np.int8(1))
        nbrs = _distinct(nbrs, flat_live.size)
        cand = nbrs[flat_live[nbrs] & (flat_count[nbrs] == 1) & ~flat_keep[nbrs]]
        k += 1
    out = []
    for d in range(3):
        parts = found_faces[d]
        index = np.concatenate([f for f, _, _ in parts]) if parts else np.zeros(0, np.int64)
        lay = (np.concatenate([np.full(f.size, n, dtype=np.int16) for f, n, _ in parts])
               if parts else np.zeros(0, np.int16))
        hi = np.concatenate([h for _, _, h in parts]) if parts else np.zeros(0, bool)
        order = np.argsort(index, kind="stable")
        out.append(DeadFaces(index[order], lay[order], hi[order]))
    return active & ~live, tuple(out)


def _take(a: np.ndarray, d: int, start: int, stop: int) -> np.ndarray:
    return a[_sl(d, start, stop)]


def inflow_profile(shape: tuple[int, int, int], axis: int) -> np.ndarray:
    """Dimensionless parabolic inflow on the inlet faces (peak 1 at the centre).

    ``u_D = [4 s (1 - s)] [4 t (1 - t)]`` with ``s, t`` the face-centre coordinates across the
    two lateral directions divided by the lateral extents (``s = (j + 1/2) / n_j``).
    Returns an array of the lateral shape (``shape`` with ``axis`` removed).
    """
    lat = [d for d in range(3) if d != axis]
    prof = []
    for d in lat:
        s = (np.arange(shape[d]) + 0.5) / shape[d]
        prof.append(4.0 * s * (1.0 - s))
    return np.multiply.outer(prof[0], prof[1])


def spacing_ratios(voxel_size: float | tuple[float, float, float] | np.ndarray
                   ) -> tuple[float, tuple[float, float, float]]:
    """Reference length and per-axis ratios of a (possibly anisotropic) voxel size.

    Returns ``(h0, (r_x, r_y, r_z))`` with ``h0 = (h_x h_y h_z)^(1/3)`` (the edge of the
    cube of the same volume) and ``r_d = h_d / h0``, so ``r_x r_y r_z = 1``: in units of
    ``h0`` every cell has volume 1 (module doc). A scalar gives ``(h, (1, 1, 1))``.
    """
    h = np.broadcast_to(np.asarray(voxel_size, dtype=float), (3,))
    if not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"voxel_size must be positive and finite, got {voxel_size!r}")
    if h[0] == h[1] == h[2]:
        return float(h[0]), (1.0, 1.0, 1.0)
    h0 = float(np.prod(h) ** (1.0 / 3.0))
    return h0, tuple(float(x / h0) for x in h)  # type: ignore[return-value]


def assemble(
    fluid: np.ndarray,
    axis: int | None,
    wall_treatment: str = "corner_zero",
    surface: WallSurface | None = None,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    apertures: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    eliminate: bool = True,
    surface_scheme: str = "auto",
    eliminate_dead_ends: bool = True,
) -> MacSystem:
    """Assemble the dimensionless MAC Stokes system.

    Parameters
    ----------
    fluid : numpy.ndarray of bool, shape (nx, ny, nz)
        Fluid cells.
    axis : int or None
        Flow axis with inflow at index 0 and outflow at the last index, or None for the
        3-periodic cell (unit body force along no axis yet: the right-hand side is zero and
        :func:`periodic_rhs` supplies it).
    wall_treatment : str
        Key of :data:`WALL_TREATMENTS`.
    surface : WallSurface, optional
        Sub-voxel no-slip (:class:`flowup.flow.subvoxel.SphereSurface`): for a velocity
        unknown whose stencil neighbour along ``sign * e_e`` is a wall, solid or corner
        face, the wall sits at ``theta`` cells and the diagonal gains ``1/theta``
        (Gibou et al. 2002) instead of the staircase coefficient, with the couplings
        rescaled as ``surface_scheme`` says. ``theta(d, e, sign, gshape)`` returns an
        array of the face-node shape ``gshape``. Domain-boundary walls, the inlet and
        the outlet keep their treatment.
    spacing : tuple of 3 float
        Cell edges ``(r_x, r_y, r_z)`` in units of the reference length (anisotropic
        cells; :func:`spacing_ratios`), with ``r_x r_y r_z = 1`` so that every cell has
        volume 1. Every coupling along ``e`` is scaled by ``1 / r_e^2`` and the gradient
        of component ``d`` by the face area ``1 / r_d`` (module doc). Default: cubes.
    apertures : tuple of 3 numpy.ndarray, optional
        Cut-cell continuity (:mod:`flowup.flow.cutcell`): the fluid area fraction of every
        face, arrays of the face-node shape (``n_d`` faces along ``d`` when periodic).
        Only faces with a positive aperture between two active cells carry velocity
        unknowns; the gradient and divergence of a face are weighted by its aperture, and
        cells are connected through open faces only. ``fluid`` is then the cut-cell
        pressure mask (:attr:`flowup.flow.cutcell.CutCells.fluid`). Bool arrays are the
        open faces with weight 1 (:meth:`flowup.flow.cutcell.CutCells.open_faces`, a
        quarter of the memory of float weights).
    eliminate : bool
        Take the decoupled velocity unknowns out of the system exactly
        (:class:`Eliminated`; default). False: keep every face unknown.
    eliminate_dead_ends : bool
        Take the flux-free cells (:func:`dead_end_cells`) and their faces out of the
        system exactly (:class:`DeadEnds`; default). False: keep them.
    surface_scheme : str
        How the ``surface`` walls enter the viscous rows: a key of
        :data:`SURFACE_SCHEMES`, or ``"auto"`` (default): ``"shortley-weller"`` with
        ``apertures`` (cut cells), ``"gibou"`` without (subvoxel), the pairs measured in
        docs/flow.md. ``"gibou"``: the diagonal gains ``1/theta``. ``"shortley-weller"``:
        the same, and along every direction ``e`` the row's couplings are divided by the
        half-sum ``L_e = (t_- + t_+)/2`` of its two neighbour distances (``theta`` at a
        surface wall, 1 otherwise), an off-diagonal one by ``sqrt(L_e L_e')`` of its two
        rows so that the matrix stays symmetric: exact for a parabolic profile across a
        gap one or two nodes wide, where ``"gibou"`` overestimates the velocity by up to
        ``1/theta``.

    Returns
    -------
    MacSystem
    """
    fluid = np.asarray(fluid, dtype=bool)
    if fluid.ndim != 3:
        raise ValueError(f"fluid must be a 3-D array, got shape {fluid.shape}")
    if wall_treatment not in WALL_TREATMENTS:
        raise ValueError(
            f"unknown wall_treatment {wall_treatment!r}; choose from {sorted(WALL_TREATMENTS)}"
        )
    g_full, g_corner = WALL_TREATMENTS[wall_treatment]
    if surface_scheme == "auto":
        surface_scheme = "gibou" if apertures is None else "shortley-weller"
    if surface_scheme not in SURFACE_SCHEMES:
        raise ValueError(f"unknown surface_scheme {surface_scheme!r}; choose from "
                         f"{['auto', *SURFACE_SCHEMES]}")
    scale_by_length = surface is not None and surface_scheme == "shortley-weller"
    rs = tuple(float(r) for r in spacing)
    if len(rs) != 3 or not all(np.isfinite(r) and r > 0 for r in rs):
        raise ValueError(f"spacing must be 3 positive numbers, got {spacing!r}")
    if abs(rs[0] * rs[1] * rs[2] - 1.0) > 1e-9:
        raise ValueError(f"spacing ratios must have product 1 (cell volume 1), got {rs}")
    # coupling coefficient along e (1/r_e^2, cell volume 1) and face area normal to d
    coup = tuple(1.0 / (r * r) for r in rs)
    area = tuple(1.0 / r for r in rs)
    shape = tuple(int(s) for s in fluid.shape)
    # 32-bit indices whenever they fit: half the memory traffic of the index arithmetic
    ix = np.int32 if (shape[0] + 1) * (shape[1] + 1) * (shape[2] + 1) < 2**31 - 1 else _IDX
    periodic = axis is None
    ncell = fluid.size

    weighted = False  # some open face has a flux weight other than 1
    if apertures is not None:
        apertures = tuple(np.asarray(a) if np.asarray(a).dtype == bool
                          else np.asarray(a, dtype=np.float32) for a in apertures)
        # midpoint weights are 0 or 1: the unknowns need no per-face weight (saves a
        # float per unknown; multiplying by 1 changes no bit)
        weighted = any(a.dtype != bool and bool(np.any((a != 0) & (a != 1)))
                       for a in apertures)
    if periodic:
        if fluid.all():
            raise ValueError("periodic cell has no solid: the permeability is unbounded")
        if not fluid.any():
            raise ValueError("periodic cell has no fluid")
        lab, ncomp = wrapping_components(fluid, apertures)
        active = lab > 0
        if ncomp == 0:
            raise ValueError(
                "periodic cell: no fluid path wraps around the cell (only closed "
                f"pores, {int(fluid.sum())} fluid cells of {ncell}): K = 0")
    else:
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
        active = outlet_connected(fluid, axis, apertures)
        if not np.take(active, 0, axis=axis).any():
            kind = "fluid" if apertures is None else "open"
            cells = "fluid cells" if apertures is None else "cut-cell fluid cells"
            raise ValueError(
                f"no {kind} path from the inlet to the outlet along axis {axis} "
                f"({cells}: {int(fluid.sum())} of {ncell})"
            )

    # pressure numbering (pinned cells removed in periodic mode)
    pinned = np.zeros(0, dtype=ix)
    if periodic:
        flat_lab = lab.ravel()  # the wrapping components, labelled above
        order = np.flatnonzero(flat_lab)
        _, first = np.unique(flat_lab[order], return_index=True)
        pinned = order[first].astype(ix)
    # flux-free cells leave the system (DeadEnds); "live" cells carry the unknowns
    live, dead_faces = active, None
    if eliminate_dead_ends:
        roots = np.zeros(ncell, dtype=bool)
        roots[pinned] = True
        dead, dead_faces = dead_end_cells(active, axis, apertures, roots.reshape(shape))
        if dead.any():
            live = active & ~dead
        else:
            dead_faces = None
        del dead, roots
    active_cells = np.flatnonzero(live.ravel()).astype(ix)
    aidx = np.full(ncell, -1, dtype=ix)
    aidx[active_cells] = np.arange(active_cells.size, dtype=ix)
    component = np.zeros(active_cells.size, dtype=ix)
    if periodic:
        component = (flat_lab[active_cells] - 1).astype(ix)
    pmask = live.ravel().copy()
    pmask[pinned] = False
    pidx = np.full(ncell, -1, dtype=ix)
    pressure_cells = np.flatnonzero(pmask).astype(ix)
    pidx[pressure_cells] = np.arange(pressure_cells.size, dtype=ix)
    full_to_reduced = pidx[active_cells]
    fc_left, fc_right = [], []
    act = active

    a_blocks = []
    g_rows, g_cols, g_vals = [], [], []
    rhs_u = []
    face_dofs = []
    weights = []
    face_ap = []
    dirichlet = (np.zeros(0, dtype=ix), np.zeros(0))
    u_offset = 0
    # eliminated (decoupled) unknowns, per block: face dofs, diagonal, rhs, force, aperture,
    # gradient entries and cells
    el_dofs, el_diag, el_rhs, el_force, el_ap, el_left, el_right = ([] for _ in range(7))
    ge_rows, ge_cols, ge_vals = [], [], []
    e_offset = 0
    # dead-end faces, per block: rows over grid face indices, rhs, force, faces, layers,
    # own and other cells and their gradient entries
    de_rows, de_rhs, de_force, de_faces, de_block, de_layer = ([] for _ in range(6))
    de_own, de_other, de_g_own, de_g_other = ([] for _ in range(4))
    grid_offset = 0
    n_faces = sum(int(np.prod(face_shape(shape, d))) for d in range(3))
    cont_rhs = np.zeros(pressure_cells.size)
    cstride = np.array([shape[1] * shape[2], shape[2], 1], dtype=ix)

    for d in range(3):
        fshape = face_shape(shape, d)
        nd = shape[d]
        # distinct faces: periodic mode drops face n_d (a copy of face 0)
        gshape = list(fshape)
        if periodic:
            gshape[d] = nd
        gshape = tuple(gshape)
        gstride = np.array([gshape[1] * gshape[2], gshape[2], 1], dtype=ix)
        left, right, dof = _face_dofs(act, d, axis, apertures)
        dofs_g = np.flatnonzero(dof).astype(ix)
        nu = dofs_g.size
        g12 = ix(gshape[1] * gshape[2])
        coords = (dofs_g // g12, (dofs_g // ix(gshape[2])) % ix(gshape[1]),
                  dofs_g % ix(gshape[2]))
        fid = np.full(gshape, -1, dtype=ix)
        fid.reshape(-1)[dofs_g] = np.arange(nu, dtype=ix)
        fid_flat = fid.reshape(-1)
        fstride = np.array([fshape[1] * fshape[2], fshape[2], 1], dtype=ix)
        face_dofs.append(coords[0] * fstride[0] + coords[1] * fstride[1] + coords[2])
        is_outlet = (coords[d] == nd) if (not periodic and d == axis) else np.zeros(nu, bool)
        w = np.where(is_outlet, 0.5, 1.0)
        weights.append(w)
        apd = apertures[d].reshape(-1)[dofs_g].astype(float) if weighted else None
        if apd is not None:
            face_ap.append(apd)
        ud_flat = None
        if not periodic and d == axis:
            ud = np.zeros(fshape)
            ud[_sl(d, 0, 1)] = np.expand_dims(inflow_profile(shape, axis), axis) * act[
                _sl(d, 0, 1)
            ]
            ud_flat = ud.reshape(-1)
            nzf = np.flatnonzero(ud_flat)
            # unpack() returns superficial face velocities: the inlet flux per face area
            dval = ud_flat[nzf] if apertures is None else (
                ud_flat[nzf] * apertures[d].reshape(-1)[nzf])
            dirichlet = (nzf, dval)

        diag = np.zeros(nu)
        rhs = np.zeros(nu)
        slots_c, slots_v = {}, {}
        for e in range(3):
            ce = coup[e]
            diag_out = diag
            diag_e = np.zeros(nu)  # the diagonal part of direction e
            rhs_e = np.zeros(nu)  # its inlet (Dirichlet) part
            # neighbour distance along -e and +e: theta at a surface wall, 1 otherwise
            # (only the Shortley-Weller rows need it)
            dist_e = {-1: np.ones(nu), 1: np.ones(nu)} if scale_by_length else None
            for s_ in (-1, 1):
                diag = np.zeros(nu)  # this neighbour's diagonal part, scaled by ce below
                theta = None if surface is None else surface.theta(d, e, s_, gshape)
                c = coords[e] + s_
                if periodic:
                    cw = np.mod(c, gshape[e])
                    nbflat = dofs_g + (cw - coords[e]) * gstride[e]
                    inside = np.ones(nu, dtype=bool)
                else:
                    inside = (c >= 0) & (c < gshape[e])
                    nbflat = np.where(inside, dofs_g + s_ * gstride[e], 0)
                nb = np.where(inside, fid_flat[nbflat], -2)
                has = nb >= 0
                cut = None
                if theta is not None:
                    # a surface between two unknowns: the coupling becomes a wall
                    th = theta.reshape(-1)[dofs_g]
                    cut = has & (th < 1.0)
                    has &= ~cut
                col = np.where(has, nb, -1)
                if e == d:
                    # normal neighbour: unknown, wall face (0), inlet (Dirichlet value) or
                    # beyond the outlet (zero-gradient ghost: no term)
                    val = -1.0
                    diag += has
                    wall = nb == -1
                    if theta is None:
                        diag += wall
                    else:
                        # walls on the domain boundary (and the inlet) stay at the face
                        ins = wall & inside
                        if ud_flat is not None and s_ == -1:
                            ins &= coords[d] > 1
                        tw = th[ins]
                        if not periodic:
                            # a domain-boundary wall face is itself the wall: theta <= 1
                            edge = (c[ins] == 0) | (c[ins] == gshape[e] - 1)
                            tw = np.where(edge, np.minimum(tw, 1.0), tw)
                        diag += wall & ~ins
                        diag[ins] += 1.0 / tw
                        diag[cut] += 1.0 / th[cut]
                        if dist_e is not None:
                            dist_e[s_][ins] = tw
                            dist_e[s_][cut] = th[cut]
                    if ud_flat is not None and s_ == -1:
                        hit = np.flatnonzero(wall)
                        rhs_e[hit] += ce * ud_flat[nbflat[hit]]
                else:
                    val = -w
                    diag += np.where(has, w, 0.0)
                    outside = nb == -2
                    if not periodic and e == axis and s_ == 1:
                        coef_out = 0.0  # tangential velocity beyond the outlet: d/dn = 0
                    else:
                        coef_out = 1.0 + g_full  # lateral boundary / inlet plane: full wall
                    miss = np.flatnonzero(nb == -1)
                    la = left.reshape(-1)[nbflat[miss]]
                    ra = right.reshape(-1)[nbflat[miss]]
                    n_solid = (~la).astype(np.int8) + (~ra).astype(np.int8)
                    coef = np.where(n_solid >= 2, 1.0 + g_full, 1.0 + g_corner)
                    if theta is not None:
                        coef = 1.0 / th[miss]
                        diag[cut] += w[cut] / th[cut]
                        if dist_e is not None:
                            dist_e[s_][miss] = th[miss]
                            dist_e[s_][cut] = th[cut]
                    diag[miss] += w[miss] * coef
                    if coef_out:
                        diag += np.where(outside, w * coef_out, 0.0)
                slots_c[(e, s_)] = col
                slots_v[(e, s_)] = np.where(has, ce * val, 0.0)
                diag_e += ce * diag
            if dist_e is not None:
                # Shortley-Weller along e, symmetrised (surface_scheme above)
                inv = 1.0 / np.sqrt(0.5 * (dist_e[-1] + dist_e[1]))  # 1 / sqrt(L_e)
                diag_e *= inv * inv
                rhs_e *= inv
                for s_ in (-1, 1):
                    # no masks: the value is 0 where there is no neighbour (col -1);
                    # one product inv_i inv_j keeps the matrix exactly symmetric
                    col, val = slots_c[(e, s_)], slots_v[(e, s_)]
                    val *= inv * inv[np.maximum(col, 0)]
                del inv
            diag_out += diag_e
            rhs += rhs_e
            diag = diag_out
        # CSR rows straight from the 7 stencil slots (columns ascending in inflow mode)
        order = [(0, -1), (1, -1), (2, -1), None, (2, 1), (1, 1), (0, 1)]
        slots_c[None] = np.arange(nu, dtype=ix)
        slots_v[None] = diag
        indptr = np.zeros(nu + 1, dtype=ix)
        counts = np.zeros(nu, dtype=ix)
        for k in order:
            counts += slots_c[k] >= 0
        np.cumsum(counts, out=indptr[1:])
        indices = np.empty(int(indptr[-1]), dtype=ix)
        data = np.empty(int(indptr[-1]))
        pos = indptr[:-1].copy()
        for k in order:
            m = slots_c[k] >= 0
            at = pos[m]
            indices[at] = slots_c[k][m]
            data[at] = slots_v[k][m]
            pos += m
        del slots_c, slots_v, pos, counts
        a = sp.csr_matrix((data, indices, indptr), shape=(nu, nu))
        if periodic:
            a.sum_duplicates()  # wrapped neighbours: unsorted, duplicates when n_e <= 2
        else:
            a.has_sorted_indices = True
        gone = None  # the dead-end faces of this block
        if dead_faces is not None and dead_faces[d].index.size:
            at = np.searchsorted(dofs_g, dead_faces[d].index)  # dead faces are dofs
            gone = np.zeros(nu, dtype=bool)
            gone[at] = True
        alone = _decoupled(a, gone) if eliminate else np.zeros(nu, dtype=bool)
        keep = ~alone if gone is None else ~alone & ~gone
        if gone is not None:
            rows_g = _kept_rows(a, gone)
            de_rows.append(sp.csr_matrix(
                (rows_g.data, face_dofs[-1][rows_g.indices].astype(np.int64) + grid_offset,
                 rows_g.indptr), shape=(rows_g.shape[0], n_faces)))
            del rows_g
            de_rhs.append(rhs[gone])
            de_force.append((w * (1.0 if apd is None else apd))[gone])
            de_faces.append(face_dofs[-1][gone].astype(np.int64))
            de_block.append(np.full(int(gone.sum()), d, dtype=np.int8))
            de_layer.append(dead_faces[d].layer)  # both in ascending face order
        el_dofs.append(face_dofs[-1][alone])
        el_diag.append(a.diagonal()[alone])
        el_rhs.append(rhs[alone])
        el_force.append(w[alone] * (1.0 if apd is None else apd[alone]))
        if apd is not None:
            el_ap.append(apd[alone])
        if not keep.all():  # the kept rows and columns only
            a = _kept_block(a, keep, columns=gone is not None)
            face_dofs[-1] = face_dofs[-1][keep]
            weights[-1] = w[keep]
            if apd is not None:
                face_ap[-1] = apd[keep]
            rhs = rhs[keep]
        a_blocks.append(a)
        # row of each face among the kept (eliminated) unknowns of the block
        row = np.cumsum(keep) - 1
        erow = np.cumsum(alone) - 1

        # cells beside each unknown face (flat cell index; -1 beyond the outlet)
        lc = list(coords)
        lc[d] = np.mod(coords[d] - 1, nd) if periodic else coords[d] - 1
        lcell = sum(lc[j] * cstride[j] for j in range(3))
        rvalid = coords[d] < nd
        rc = list(coords)
        rc[d] = np.minimum(coords[d], nd - 1)
        rcell = sum(rc[j] * cstride[j] for j in range(3))
        cl, cr = aidx[lcell], np.where(rvalid, aidx[rcell], -1)
        fc_left.append(cl[keep])
        fc_right.append(cr[keep])
        if gone is not None:
            high = dead_faces[d].high
            lo_c, hi_c = lcell[gone].astype(np.int64), np.where(rvalid, rcell, -1)[gone]
            g = area[d] * (np.ones(lo_c.size) if apd is None else apd[gone])
            de_own.append(np.where(high, hi_c, lo_c))
            de_other.append(np.where(high, lo_c, hi_c).astype(np.int64))
            de_g_own.append(np.where(high, g, -g))
            de_g_other.append(-de_g_own[-1])
        el_left.append(cl[alone])
        el_right.append(cr[alone])
        lp = pidx[lcell]
        rp = np.where(rvalid, pidx[rcell], -1)
        for faces, rows, cols, vals, off in ((keep, g_rows, g_cols, g_vals, u_offset),
                                             (alone, ge_rows, ge_cols, ge_vals, e_offset)):
            number = row if faces is keep else erow
            rows_l = np.flatnonzero((lp >= 0) & faces)
            rows_r = np.flatnonzero((rp >= 0) & faces)
            rows += [number[rows_l] + off, number[rows_r] + off]
            cols += [lp[rows_l], rp[rows_r]]
            if apd is None:
                vals += [np.full(rows_l.size, -area[d]), np.full(rows_r.size, area[d])]
            else:
                vals += [-area[d] * apd[rows_l], area[d] * apd[rows_r]]

        # continuity rhs: inlet faces are the low faces of the first cell layer;
        # G^T u = -div(u_dofs) = div(u_dirichlet) = -u_D there
        if ud_flat is not None:
            first = np.zeros(shape, dtype=bool)
            first[_sl(d, 0, 1)] = True
            cells0 = np.flatnonzero(first & act)
            face0 = np.ravel_multi_index(np.unravel_index(cells0, shape), fshape)
            p0 = pidx[cells0]
            okp = p0 >= 0
            a0 = 1.0 if apertures is None else apertures[d].reshape(-1)[face0[okp]]
            cont_rhs[p0[okp]] -= area[d] * a0 * ud_flat[face0[okp]]

        rhs_u.append(rhs)
        grid_offset += int(np.prod(fshape))
        u_offset += int(keep.sum())
        e_offset += int(alone.sum())
        del fid, left, right, dof, coords, a

    G = sp.csr_matrix(
        (np.concatenate(g_vals), (np.concatenate(g_rows), np.concatenate(g_cols))),
        shape=(u_offset, pressure_cells.size),
    )
    eliminated = None
    if e_offset:
        G_e = sp.csr_matrix(
            (np.concatenate(ge_vals), (np.concatenate(ge_rows), np.concatenate(ge_cols))),
            shape=(e_offset, pressure_cells.size),
        )
        diag_e, rhs_e = np.concatenate(el_diag), np.concatenate(el_rhs)
        cont_rhs -= G_e.T @ (rhs_e / diag_e)
        eliminated = Eliminated(
            face_dofs=tuple(f.astype(ix, copy=False) for f in el_dofs),  # type: ignore[arg-type]
            diagonal=diag_e, rhs=rhs_e, force=np.concatenate(el_force).astype(float),
            aperture=np.concatenate(el_ap) if weighted else None,
            gradient=G_e,
            face_cells=(np.concatenate(el_left).astype(ix), np.concatenate(el_right).astype(ix)))
    del el_dofs, el_diag, el_rhs, el_force, el_ap, el_left, el_right, ge_rows, ge_cols, ge_vals
    dead_ends = None
    if de_rows:
        layer = np.concatenate(de_layer)
        order = np.argsort(-layer.astype(np.int32), kind="stable")  # the last layer first
        rows = sp.vstack(de_rows, format="csr")[order]
        columns, local = np.unique(rows.indices, return_inverse=True)
        rows = sp.csr_matrix((rows.data, local.reshape(-1), rows.indptr),
                             shape=(rows.shape[0], columns.size))
        own = np.concatenate(de_own)[order]
        dead_ends = DeadEnds(
            cells=own, faces=np.concatenate(de_faces)[order],
            block=np.concatenate(de_block)[order], layer=layer[order],
            other=np.concatenate(de_other)[order],
            gradient=(np.concatenate(de_g_own)[order], np.concatenate(de_g_other)[order]),
            rows=rows, columns=columns.astype(np.int64),
            rhs=np.concatenate(de_rhs)[order], force=np.concatenate(de_force)[order])
    del de_rows, de_rhs, de_force, de_faces, de_block, de_layer, de_own, de_other
    del de_g_own, de_g_other
    rhs = np.concatenate(rhs_u + [cont_rhs])
    def compact(a: np.ndarray) -> np.ndarray:
        return a.astype(ix, copy=False)

    face_dofs = [compact(f) for f in face_dofs]
    fc = (compact(np.concatenate(fc_left)), compact(np.concatenate(fc_right)))
    del fc_left, fc_right
    weights = [w.astype(np.float32) for w in weights]
    return MacSystem(
        shape=shape,  # type: ignore[arg-type]
        axis=axis,
        active=active,
        pressure_cells=pressure_cells,
        pinned_cells=pinned,
        face_dofs=tuple(face_dofs),  # type: ignore[arg-type]
        A=tuple(a_blocks),  # type: ignore[arg-type]
        G=G,
        rhs=rhs,
        dirichlet=dirichlet,
        row_weight=tuple(weights),  # type: ignore[arg-type]
        active_cells=active_cells,
        face_cells=fc,
        full_to_reduced=full_to_reduced,
        component=component,
        aperture=np.concatenate(face_ap).astype(np.float32) if weighted else None,
        eliminated=eliminated,
        dead_ends=dead_ends,
        cut_cells=apertures is not None,
        face_area=tuple(float(a) for a in area),  # type: ignore[arg-type]
    )


def _kept_rows(a: sp.csr_matrix, rows: np.ndarray) -> sp.csr_matrix:
    """``a[rows]`` (a boolean row mask) with all columns, without fancy indexing."""
    pick = np.flatnonzero(rows)
    pos = _row_entries(a, pick)
    indptr = np.zeros(pick.size + 1, dtype=np.int64)
    np.cumsum(a.indptr[pick + 1] - a.indptr[pick], out=indptr[1:])
    return sp.csr_matrix((a.data[pos], a.indices[pos], indptr),
                         shape=(pick.size, a.shape[1]))


def periodic_rhs(system: MacSystem, direction: int) -> np.ndarray:
    """Right-hand side for a unit body force along ``direction`` (periodic mode)."""
    rhs = np.zeros(system.n)
    off = int(sum(system.n_u_blocks[:direction]))
    rhs[off : off + system.n_u_blocks[direction]] = system.row_weight[direction]
    if system.aperture is not None:  # the force acts on the fluid part of the face
        rhs[off : off + system.n_u_blocks[direction]] *= system.aperture[
            off : off + system.n_u_blocks[direction]]
    el = system.eliminated
    if el is not None:  # the eliminated rows' force, moved into continuity
        rhs[system.n_u :] -= el.gradient.T @ (el.force_rhs(direction) / el.diagonal)
    return rhs


def unpack(system: MacSystem, x: np.ndarray, direction: int | None = None,
           ) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Grid arrays from a solution vector: pressure (NaN off the active cells) and the
    three staggered velocity arrays (Dirichlet inflow included, zero on wall faces).

    With cut-cell apertures the velocity is the superficial face velocity (the face's
    flux weight times the unknown, i.e. the flux per face area). Eliminated unknowns
    (:class:`Eliminated`) are recovered from the pressure; in periodic mode that
    needs the body-force ``direction`` of the solve (:func:`periodic_rhs`)."""
    shape = system.shape
    el = system.eliminated
    u_el = None
    if el is not None and el.diagonal.size:
        if system.axis is None and direction is None:
            raise ValueError("unpack: a periodic system with eliminated unknowns needs "
                             "the body-force direction")
        f_e = el.rhs if system.axis is not None else el.force_rhs(direction)
        u_el_raw = el.velocity(x[system.n_u :], f_e)  # the unknowns' own values
        u_el = u_el_raw if el.aperture is None else u_el_raw * el.aperture
    p = np.full(int(np.prod(shape)), np.nan)
    p[system.pressure_cells] = x[system.n_u :]
    p[system.pinned_cells] = 0.0
    de = system.dead_ends
    if de is not None and system.axis is None and direction is None:
        raise ValueError("unpack: a periodic system with dead ends needs the body-force "
                         "direction")
    u_columns = None if de is None else np.zeros(de.columns.size)
    vel = []
    o = 0
    grid_offset = 0
    for d in range(3):
        fs = face_shape(shape, d)
        u = np.zeros(int(np.prod(fs)))
        if d == system.axis:
            u[system.dirichlet[0]] = system.dirichlet[1]
        m = system.face_dofs[d].size
        u[system.face_dofs[d]] = x[o : o + m]
        e0 = 0 if el is None else int(sum(el.n_blocks[:d]))
        if u_el is not None:
            u[el.face_dofs[d]] = u_el_raw[e0 : e0 + el.n_blocks[d]]
        if de is not None:  # the unknowns the dead-end rows couple to (not superficial)
            lo, hi = np.searchsorted(de.columns, [grid_offset, grid_offset + u.size])
            u_columns[lo:hi] = u[de.columns[lo:hi] - grid_offset]
        grid_offset += u.size
        if system.aperture is not None:
            u[system.face_dofs[d]] *= system.aperture[o : o + m]
        o += m
        if u_el is not None:
            u[el.face_dofs[d]] = u_el[e0 : e0 + el.n_blocks[d]]
        u = u.reshape(fs)
        if system.axis is None:
            u[_sl(d, shape[d], shape[d] + 1)] = u[_sl(d, 0, 1)]
        vel.append(u)
    if de is not None:
        p = de.pressure(p, u_columns, None if system.axis is not None else direction)
    return p.reshape(shape), tuple(vel)


def _sl(d: int, a: int, b: int) -> tuple[slice, ...]:
    s = [slice(None)] * 3
    s[d] = slice(a, b)
    return tuple(s)
