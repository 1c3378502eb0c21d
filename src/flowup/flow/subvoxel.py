"""Sub-voxel no-slip on exact sphere surfaces (``flow.boundary: subvoxel``).

The staircase treatment (:mod:`flowup.flow.mac`, rule-I cells) puts the no-slip wall of a
velocity unknown on the grid: half a cell away (reflection) or at the neighbouring face.
For geometries given as spheres the true wall position is known. For every velocity
unknown ``u`` at face position ``x`` whose stencil neighbour ``x + s h e_k`` is not an
unknown (a wall, solid or corner face), :class:`SphereSurface` gives the fractional
distance ``theta`` (in units of ``h``) from ``x`` to the first sphere surface crossed
along ``s e_k``. The assembly then uses the symmetric second-order Dirichlet
discretisation of Gibou, Fedkiw, Cheng & Kang (2002, J. Comput. Phys. 176, 205): the
missing neighbour is replaced by the linear extrapolation through ``u`` and the wall value
0 at ``theta h``, which changes only the diagonal, by ``1/theta`` (the staircase rule is
``theta = 1/2`` for a plane wall half a cell away, ``theta = 1`` for a zero at the
neighbouring face). The velocity blocks stay symmetric positive definite, so the block
preconditioner is unchanged.

Choices (measured, see docs/flow.md, "Sub-voxel boundary"):

* ``theta`` is clipped to ``[theta_min, theta_max]`` = ``[0.05, 1.5]``. A neighbour
  that is not an unknown (its face touches a rule-I solid cell) may still lie in the
  fluid; its velocity is not used, the wall is extrapolated to the true surface up to
  1.5 cells away (``theta_max`` also where no surface is crossed within that reach).
  Clipping at 1 instead (a zero at the neighbouring face, staircase-like) biases K low
  by up to 7 % on coarse sphere arrays. ``theta_min`` bounds the diagonal
  (``<= 1/theta_min``) when a surface passes right next to a node; 0.02-0.1 change K
  by < 1 % at 12-16 cells per period.
* A surface crossed between two velocity unknowns (a thin sliver of sphere, or a node
  inside a sphere between two fluid cell centres) cuts their coupling: both rows see a
  wall at their own ``theta`` (the matrix stays symmetric); a node inside a sphere gets
  ``theta_min`` in every direction.
* Pressure cells and continuity stay on the rule-I (cell-centre) mask.
* :mod:`flowup.flow.cutcell` uses the same ``theta`` in the symmetrised Shortley-Weller
  rows (``flowup.flow.mac.assemble``, ``surface_scheme``); here they would lower the
  packing K at coarse grids further (docs/flow.md), so ``subvoxel`` keeps Gibou's.
* The spheres are clipped to the box ``box_lo .. box_hi`` (for inflow domains the pad
  layers before the inlet carry no solid, as in the rule-I mask).

Coordinates are in voxel units of the grid: cell ``(i, j, k)`` spans
``[i, i+1] x [j, j+1] x [k, k+1]``; a face of component ``d`` with index ``m`` along ``d``
lies at ``x_d = m`` and at ``x_j = i_j + 1/2`` across. With anisotropic cells
(``spacing = (r_x, r_y, r_z)``, the cell edges in the unit of the radii) a sphere is an
ellipsoid in these coordinates: distances are measured as ``sum_j (r_j dx_j)^2`` and
``theta`` stays the fraction of the neighbour distance ``r_e`` along ``e``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: default lower clip of theta (see module doc)
THETA_MIN = 0.05
#: default upper clip of theta, also used where no surface is within reach
THETA_MAX = 1.5

#: entries per vectorised chunk of the line enumeration
_CHUNK = 1 << 19


@dataclass(frozen=True)
class SphereSurface:
    """Sphere surfaces in the voxel coordinates of a grid, for sub-voxel no-slip.

    Attributes
    ----------
    centres : numpy.ndarray, shape (n, 3)
        Sphere centres in voxel units (the grid's cell ``(0, 0, 0)`` spans ``[0, 1]^3``).
    radii : numpy.ndarray, shape (n,)
        Radii in voxel units.
    shape : tuple of int
        Cell-grid shape.
    periodic : bool
        Wrap spheres and lines around the grid (periodic cell).
    box_lo, box_hi : tuple of float
        The spheres are clipped to this box (voxel units; default the grid): the surface
        seen by the flow is the part of the sphere surfaces inside it, plus the box faces
        where a sphere is cut (non-periodic only).
    theta_min, theta_max : float
        Clips of ``theta`` (``theta_max`` also where no surface is within reach).
    spacing : tuple of 3 float
        Cell edges in the unit of ``radii`` (default cubes of edge 1); ``centres`` stay in
        cell indices (module doc).
    """

    centres: np.ndarray
    radii: np.ndarray
    shape: tuple[int, int, int]
    periodic: bool = False
    box_lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    box_hi: tuple[float, float, float] | None = None
    theta_min: float = THETA_MIN
    theta_max: float = THETA_MAX
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        c = np.asarray(self.centres, dtype=float).reshape(-1, 3)
        r = np.asarray(self.radii, dtype=float).reshape(-1)
        if c.shape[0] != r.shape[0]:
            raise ValueError(f"{c.shape[0]} centres but {r.shape[0]} radii")
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r > 0)):
            raise ValueError("sphere centres must be finite and radii positive")
        if not 0.0 < self.theta_min <= 1.0 <= self.theta_max:
            raise ValueError(f"need 0 < theta_min <= 1 <= theta_max, got "
                             f"{self.theta_min!r}, {self.theta_max!r}")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "radii", r)
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        if self.box_hi is None:
            object.__setattr__(self, "box_hi", tuple(float(s) for s in self.shape))

    def theta(self, d: int, e: int, sign: int, gshape: tuple[int, int, int]) -> np.ndarray:
        """Fractional distance from each face node of component ``d`` to the first sphere
        surface along ``sign * e_e``, clipped to ``[theta_min, theta_max]``.

        Parameters
        ----------
        d : int
            Velocity component (faces normal to ``d``).
        e : int
            Stencil direction.
        sign : int
            +1 or -1.
        gshape : tuple of int
            Shape of the face-node array (``shape`` with ``n_d + 1`` along ``d``, or
            ``n_d`` in periodic mode).

        Returns
        -------
        numpy.ndarray of float32, shape ``gshape``
            ``theta`` in ``[theta_min, theta_max]``; ``theta_max`` where no surface is
            within that reach; ``theta_min`` at nodes inside a sphere.
        """
        gshape = tuple(int(g) for g in gshape)
        key = (d, e, sign, gshape)
        dist = self._cache.pop(key, None)
        if dist is None:
            # both senses from one enumeration of the lines; keep the other for later
            both = surface_distance(self.centres, self.radii, gshape, d, e, (-1, 1),
                                    periodic=self.periodic, box_lo=self.box_lo,
                                    box_hi=self.box_hi, reach=self.theta_max,
                                    spacing=self.spacing)
            for k in [k for k in self._cache if k[0] != "inside" and k[0] != d]:
                del self._cache[k]  # distances of another component are no longer needed
            self._cache[(d, e, -sign, gshape)] = both[-sign]
            dist = both[sign]
        # nodes inside a sphere (between two fluid cell centres on a short chord): wall
        # right at the node; the clip also turns "no surface within reach" (inf) into
        # theta_max
        np.copyto(dist, np.float32(0.0), where=self.inside_nodes(d, gshape))
        np.clip(dist, self.theta_min, self.theta_max, out=dist)
        return dist

    def inside_nodes(self, d: int, gshape: tuple[int, int, int]) -> np.ndarray:
        """Face nodes of component ``d`` strictly inside a sphere (the part of it in the
        box when not periodic): bool array of the face-node shape ``gshape``, computed
        once per component and shared (read-only) with the callers (:meth:`theta`,
        :func:`flowup.flow.cutcell.cut_cells`).

        >>> s = SphereSurface(np.array([[2.0, 2.0, 2.0]]), [1.0], (4, 4, 4))
        >>> s.inside_nodes(0, (5, 4, 4))[:, 1, 1].tolist()  # faces x = 0 .. 4 at y = z = 1.5
        [False, False, True, False, False]
        """
        gshape = tuple(int(g) for g in gshape)
        key = ("inside", d, gshape)
        if key in self._cache:
            return self._cache[key]
        off = [0.5, 0.5, 0.5]
        off[d] = 0.0
        inside = inside_spheres(self.centres, self.radii, gshape, tuple(off),
                                self.periodic, strict=True, spacing=self.spacing)
        if not self.periodic:
            # the spheres are clipped to the box: nothing is inside them outside it
            for j in range(3):
                x = np.arange(gshape[j]) + off[j]
                out = (x < self.box_lo[j]) | (x > self.box_hi[j])
                view = [None, None, None]
                view[j] = slice(None)
                inside &= ~out[tuple(view)]
        inside.flags.writeable = False
        self._cache[key] = inside
        return inside


def surface_distance(
    centres: np.ndarray,
    radii: np.ndarray,
    gshape: tuple[int, int, int],
    d: int,
    e: int,
    sign: int | tuple[int, ...],
    periodic: bool = False,
    box_lo: tuple[float, float, float] = (0.0, 0.0, 0.0),
    box_hi: tuple[float, float, float] | None = None,
    reach: float = 1.0,
    inside: bool = False,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> np.ndarray:
    """Distance (voxel units) from every face node of component ``d`` to the first sphere
    surface entered along ``sign * e_e``, ``inf`` if none within ``reach``.

    O(number of spheres x lattice lines through each): every sphere enumerates the node
    lines parallel to ``e_e`` that cross it; the entry point of each line (the exit when
    looking back) is attributed to the nodes within ``reach`` before it. Nodes inside a
    sphere are not detected (they see the next surface ahead).

    Parameters
    ----------
    centres, radii : numpy.ndarray
        Spheres in voxel units.
    gshape : tuple of int
        Shape of the node array; node index ``i`` along axis ``j`` is at
        ``i + (0 if j == d else 1/2)``.
    d, e : int
        Component and direction.
    sign : int or tuple of int
        Sense (+1 or -1), or several: then a dict sense -> array.
    periodic : bool
        Wrap node indices modulo ``gshape`` (the period is ``gshape`` along every axis).
    box_lo, box_hi : tuple of float
        The spheres are clipped to this box (``box_hi`` None: ``gshape``); ignored when
        periodic.
    reach : float
        Largest distance reported.
    inside : bool
        Instead: 0 at the nodes strictly inside a chord shorter than one cell along
        ``e_e`` (the only nodes inside a sphere that can carry a velocity unknown when
        ``e == d``), inf elsewhere.
    spacing : tuple of 3 float
        Cell edges in the unit of ``radii`` (anisotropic cells; ``centres`` in indices).

    Returns
    -------
    numpy.ndarray of float32, shape ``gshape`` (dict of them if ``sign`` is a tuple)
    """
    gshape = tuple(int(s) for s in gshape)
    signs = sign if isinstance(sign, tuple) else (sign,)
    outs = {s_: np.full(gshape, np.inf, dtype=np.float32) for s_ in signs}
    out = outs[signs[0]]
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    r = np.asarray(radii, dtype=float).reshape(-1)
    if c.shape[0] == 0:
        return outs if isinstance(sign, tuple) else out
    lo = np.asarray(box_lo, dtype=float)
    hi = np.asarray(gshape if box_hi is None else box_hi, dtype=float)
    off = np.full(3, 0.5)
    off[d] = 0.0
    a, b = (j for j in range(3) if j != e)
    sp = np.asarray(spacing, dtype=float).reshape(3)
    first_a = np.ceil(c[:, a] - r / sp[a] - off[a]).astype(np.int64)
    first_b = np.ceil(c[:, b] - r / sp[b] - off[b]).astype(np.int64)
    width = np.floor(2.0 * r / min(sp[a], sp[b])).astype(np.int64) + 2
    # step s reaches the nodes at distances [s, s + 1) before the crossing
    nsteps = int(np.floor(reach)) + 1
    flat_out = out.reshape(-1)  # the ``inside`` marks
    strides = np.array([gshape[1] * gshape[2], gshape[2], 1], dtype=np.int64)
    for w in np.unique(width):
        sel = np.flatnonzero(width == w)
        per = max(1, _CHUNK // int(w * w))
        k = np.arange(w, dtype=np.int64)
        for s0 in range(0, sel.size, per):
            idx = sel[s0 : s0 + per]
            ia = first_a[idx, None, None] + k[None, :, None]
            ib = first_b[idx, None, None] + k[None, None, :]
            ya = (ia + off[a] - c[idx, a, None, None]) * sp[a]
            yb = (ib + off[b] - c[idx, b, None, None]) * sp[b]
            h2 = (r[idx] ** 2)[:, None, None] - ya * ya - yb * yb
            m = h2 > 0
            sph, ja, jb = np.nonzero(m)
            half = np.sqrt(h2[m]) / sp[e]  # half chord in cells along e
            la = ia[sph, ja, 0]
            lb = ib[sph, 0, jb]
            ce = c[idx[sph], e]
            z_in, z_out = ce - half, ce + half
            if not periodic:
                # the spheres are clipped to the box: chords too, lines outside dropped
                pa, pb = la + off[a], lb + off[b]
                z_in, z_out = np.maximum(z_in, lo[e]), np.minimum(z_out, hi[e])
                keep = ((z_in < z_out) & (pa >= lo[a]) & (pa <= hi[a]) & (pb >= lo[b])
                        & (pb <= hi[b]))
                z_in, z_out, la, lb = z_in[keep], z_out[keep], la[keep], lb[keep]
            if inside:
                short = z_out - z_in < 1.0
                zlo, zhi = z_in[short], z_out[short]
                ie = np.floor(zlo - off[e]).astype(np.int64) + 1
                ok = ie + off[e] < zhi
                ii = [None, None, None]
                ii[a], ii[b], ii[e] = la[short][ok], lb[short][ok], ie[ok]
                _min_at(flat_out, ii, np.zeros(int(ok.sum())), gshape, strides, periodic)
                continue
            for sg in signs:
                zc = z_in if sg > 0 else z_out  # entry point seen from the nodes behind it
                # nodes before the crossing along sg*e: z = ie + off[e]
                if sg > 0:
                    base = np.floor(zc - off[e]).astype(np.int64)
                else:
                    base = np.ceil(zc - off[e]).astype(np.int64)
                for step in range(nsteps):
                    ie = base - sg * step
                    t = sg * (zc - (ie + off[e]))
                    ok = (t >= 0) & (t <= reach)
                    ii = [None, None, None]
                    ii[a], ii[b], ii[e] = la[ok], lb[ok], ie[ok]
                    _min_at(outs[sg].reshape(-1), ii, t[ok], gshape, strides, periodic)
    return outs if isinstance(sign, tuple) else out


def _min_at(flat: np.ndarray, ii: list, t: np.ndarray, gshape: tuple[int, int, int],
            strides: np.ndarray, periodic: bool) -> None:
    """``flat[node] = min(flat[node], t)`` for node indices ``ii`` (wrapped or clipped)."""
    if periodic:
        ii = [np.mod(ii[j], gshape[j]) for j in range(3)]
    else:
        keep = np.ones(t.size, dtype=bool)
        for j in range(3):
            keep &= (ii[j] >= 0) & (ii[j] < gshape[j])
        ii = [x[keep] for x in ii]
        t = t[keep]
    lin = ii[0] * strides[0] + ii[1] * strides[1] + ii[2] * strides[2]
    np.minimum.at(flat, lin, t.astype(np.float32))


def sphere_fluid(centres: np.ndarray, radii: np.ndarray, shape: tuple[int, int, int],
                 periodic: bool = False,
                 spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """Rule-I fluid mask of spheres in voxel units: a cell is fluid iff its centre lies
    outside every sphere (strictly; a centre on a surface is solid).

    Parameters
    ----------
    centres, radii : numpy.ndarray
        Spheres in voxel units.
    shape : tuple of int
        Cell-grid shape.
    periodic : bool
        Spheres crossing a face of the grid wrap around.
    spacing : tuple of 3 float
        Cell edges in the unit of ``radii`` (``centres`` in cell indices).

    Returns
    -------
    numpy.ndarray of bool, shape ``shape``
    """
    return ~inside_spheres(centres, radii, shape, (0.5, 0.5, 0.5), periodic,
                           spacing=spacing)


def inside_spheres(centres: np.ndarray, radii: np.ndarray, shape: tuple[int, int, int],
                   offset: tuple[float, float, float], periodic: bool = False,
                   strict: bool = False,
                   spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> np.ndarray:
    """Nodes ``index + offset`` (voxel units) inside at least one sphere.

    ``strict`` excludes nodes on a surface (default: a node on a surface is inside).
    ``spacing``: cell edges in the unit of ``radii`` (``centres`` in cell indices).
    Spheres are stamped over their bounding boxes in chunks (no loop over spheres).
    """
    shape = tuple(int(s) for s in shape)
    solid = np.zeros(shape, dtype=bool)
    flat = solid.reshape(-1)
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    r = np.asarray(radii, dtype=float).reshape(-1)
    off = np.asarray(offset, dtype=float)
    sp = np.asarray(spacing, dtype=float).reshape(3)
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    first = np.ceil(c - r[:, None] / sp - off).astype(np.int64)
    width = np.floor(2.0 * r / sp.min()).astype(np.int64) + 2
    for w in np.unique(width):
        sel = np.flatnonzero(width == w)
        per = max(1, _CHUNK // int(w**3))
        k = np.arange(w, dtype=np.int64)
        for s0 in range(0, sel.size, per):
            idx = sel[s0 : s0 + per]
            d2 = np.zeros((idx.size, w, w, w))
            lin = np.zeros((idx.size, w, w, w), dtype=np.int64)
            valid = np.ones((idx.size, w, w, w), dtype=bool)
            for j in range(3):
                cells = first[idx, j, None] + k[None, :]
                dist = (cells + off[j] - c[idx, j, None]) * sp[j]
                view = [slice(None), None, None, None]
                view[j + 1] = slice(None)
                d2 += (dist * dist)[tuple(view)]
                if periodic:
                    cj = np.mod(cells, shape[j])
                else:
                    valid &= ((cells >= 0) & (cells < shape[j]))[tuple(view)]
                    cj = np.clip(cells, 0, shape[j] - 1)
                lin += (cj * strides[j])[tuple(view)]
            r2 = (r[idx] ** 2)[:, None, None, None]
            hit = valid & ((d2 < r2) if strict else (d2 <= r2))
            flat[lin[hit]] = True
    return solid


def domain_surface(
    positions: np.ndarray,
    radii: np.ndarray,
    origin: tuple[float, float, float] | np.ndarray,
    voxel_size: float | tuple[float, float, float],
    shape: tuple[int, int, int],
    *,
    axis: int | None = None,
    pad_cells: int = 0,
    theta_min: float = THETA_MIN,
    theta_max: float = THETA_MAX,
) -> SphereSurface:
    """The sphere surfaces of a packing in the voxel coordinates of a flow domain.

    Parameters
    ----------
    positions, radii : numpy.ndarray
        Sphere centres and radii in metres (or any length unit shared with ``origin`` and
        ``voxel_size``).
    origin : array_like, shape (3,)
        Lower corner of cell ``(0, 0, 0)`` of the domain (the ``origin`` of a
        ``fluid_*.h5`` artifact: the trim added, the pad subtracted along ``axis``).
    voxel_size : float or tuple of 3 float
        Voxel edge, or the edges ``(h_x, h_y, h_z)`` of anisotropic cells.
    shape : tuple of int
        Shape of the flow domain.
    axis : int, optional
        Flow axis of an inflow domain (:class:`flowup.pore.geometry.FluidDomain`); None
        for a periodic cell (the whole grid is the period, spheres wrap around).
    pad_cells : int
        Fluid layers before the inlet (inflow domains): the spheres are clipped to the
        sample box, the domain without the pad.

    Returns
    -------
    SphereSurface
    """
    from flowup.flow.mac import spacing_ratios

    h0, rs = spacing_ratios(voxel_size)
    h = np.asarray(rs) * h0
    c = (np.asarray(positions, dtype=float) - np.asarray(origin, dtype=float)) / h
    r = np.asarray(radii, dtype=float) / h0
    shape = tuple(int(s) for s in shape)
    if axis is None:
        return SphereSurface(c, r, shape, periodic=True, theta_min=theta_min,
                             theta_max=theta_max, spacing=rs)
    lo = [0.0, 0.0, 0.0]
    lo[axis] = float(pad_cells)
    return SphereSurface(c, r, shape, periodic=False, box_lo=tuple(lo),
                         box_hi=tuple(float(s) for s in shape), theta_min=theta_min,
                         theta_max=theta_max, spacing=rs)
