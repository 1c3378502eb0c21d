"""Cut-cell continuity on exact sphere surfaces (``flow.boundary: cutcell``).

:mod:`flowup.flow.subvoxel` puts the no-slip wall of the velocity rows on the true
sphere surfaces but keeps pressure and continuity on the rule-I (cell-centre) mask: a
cell whose centre lies inside a sphere is closed even if most of it is fluid, so narrow
throats that are open between the true spheres are shut on coarse grids. The cut-cell
variant takes the geometry of the continuity equation from the spheres as well:

* **fractions** (:func:`cut_cells`): the fluid volume fraction ``phi`` of every cell
  and the fluid area fraction (aperture) ``a`` of every face, by sampling ``s^3`` points
  per cell and ``s^2`` per face (midpoint rule on a regular sub-grid, exact spheres,
  clipped to the sample box as in :class:`~flowup.flow.subvoxel.SphereSurface`);
* **pressure unknowns** in every cell with ``phi >= phi_min``, face-connected through
  faces with ``a >= a_min`` (to the outlet in inflow mode);
* **velocity unknowns** on every face with ``a >= a_min`` between two pressure cells,
  unless the face's own centre lies inside a sphere (``solid_faces = "closed"``,
  default: the velocity at that point is zero; ``"wall"``, the earlier scheme, keeps an
  unknown there with the wall at its node); the unknown is the velocity at the face
  centre and its flux through the face is the midpoint rule, ``u`` per unit face area
  (``face_weights = "midpoint"``, default), so the apertures only decide which faces and
  cells exist;
* **continuity** is the balance of those fluxes, ``sum w (u_hi - u_lo)`` with the face
  weights ``w`` (1, or the aperture ``a`` with ``face_weights = "aperture"``); the
  gradient is its negative transpose, so the saddle-point matrix stays symmetric and the
  block preconditioner applies (its Schur approximation uses ``w^2 W``);
* the **viscous rows** have the sub-voxel walls of ``subvoxel`` (the distance ``theta``
  to the true surface) in the symmetrised Shortley-Weller form
  (``flowup.flow.mac.assemble``, ``surface_scheme``): the couplings of each direction
  are scaled by the half-sum of the row's two neighbour distances, which is exact for a
  parabolic profile across a gap one or two nodes wide, where the bare Gibou ``1/theta``
  diagonal of ``subvoxel`` overestimates the velocity by up to ``1/theta``;
* the body force of a periodic cell is ``w f`` on every face;
* the returned face velocity is the flux per face area, ``w u`` (superficial), so the
  flux through a cross-section, the periodic mean velocity and the Darcy upscaling
  (:mod:`flowup.upscale`) need no change.

The two choices go together (docs/flow.md, "Cut-cell continuity"): Gibou walls with
aperture weights (the former scheme, ``surface_scheme="gibou"``,
``face_weights="aperture"``) had two errors of opposite sign that partly cancelled
(Zick & Homsy at 12 cells up to 4.5 %); Shortley-Weller walls with midpoint fluxes are
within 1.9 % there. Each half alone is worse: Gibou walls with midpoint fluxes reach
8.8 % on those arrays, Shortley-Weller walls with aperture weights give a third less K
on the DEM packing at 4.5 cells per diameter.

Coordinates are in voxel units as in :mod:`flowup.flow.subvoxel`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: default sub-samples per cell edge for the fractions (measured, docs/flow.md)
SAMPLES = 4
#: default smallest cell fluid fraction that carries a pressure unknown
PHI_MIN = 0.1
#: default smallest face aperture that carries a velocity unknown
APERTURE_MIN = 0.05

#: how an open face's velocity enters its flux (the divergence and gradient weights)
FACE_WEIGHTS: dict[str, str] = {
    "aperture": "a u: the unknown is the mean velocity over the fluid part of the face",
    "midpoint": "u: the unknown is the velocity at the face centre (midpoint rule)",
}

#: what becomes of an open face whose centre lies inside a sphere (measured, docs/flow.md)
SOLID_FACES: dict[str, str] = {
    "closed": "no velocity unknown: the velocity at a point inside a sphere is zero",
    "wall": "an unknown with the wall at its node (theta_min along every direction)",
}

_CHUNK = 1 << 19


def check_solid_faces(solid_faces: str) -> str:
    """``solid_faces`` if it is a key of :data:`SOLID_FACES`, else a ValueError naming
    the choices (:func:`cut_cells` and the test geometries share it).

    >>> check_solid_faces("closed")
    'closed'
    """
    if solid_faces not in SOLID_FACES:
        raise ValueError(f"unknown solid_faces {solid_faces!r}; choose from "
                         f"{list(SOLID_FACES)}")
    return solid_faces


def _count_dtype(per_entry: int):
    """The smallest unsigned integer type that holds ``0 .. per_entry``."""
    for dtype in (np.uint8, np.uint16, np.uint32):
        if per_entry <= np.iinfo(dtype).max:
            return dtype
    raise ValueError(f"{per_entry} samples per entry is too many")


def _fraction_table(per_entry: int) -> np.ndarray:
    """``table[c]``: the float32 fluid fraction of an entry with ``c`` solid samples of
    ``per_entry`` (the very values :func:`sampled_fraction` returns)."""
    return (1.0 - np.arange(per_entry + 1) / float(per_entry)).astype(np.float32)


@dataclass(frozen=True)
class CutCells:
    """Fluid fractions of the cells and faces of a grid (cut-cell continuity).

    :func:`cut_cells` stores the sampled fractions exactly, as the number of solid samples
    of each cell and face (one byte each up to 6 samples per edge for cells, 15 for faces:
    a quarter of the float32 fractions, 100 MB less at 200^3); a geometry with other
    fractions (e.g. the test geometries) passes float arrays and no ``samples``. Read
    them as fractions through :attr:`volume` and :attr:`apertures` (float32 from the
    counts, computed on each access; the given arrays otherwise).

    Attributes
    ----------
    volume_data : numpy.ndarray, shape ``shape``
        The fluid volume fraction of each cell, in [0, 1] (float), or with ``samples`` its
        number of solid samples (of ``samples^3``, unsigned integers).
    aperture_data : tuple of 3 numpy.ndarray
        The fluid area fraction of each face of component ``d``, arrays of the face-node
        shape (``shape`` with ``n_d + 1`` along ``d``, ``n_d`` when periodic), in [0, 1]
        (float), or with ``samples`` its number of solid samples (of ``samples^2``).
    phi_min, aperture_min : float
        Thresholds: cells with ``volume >= phi_min`` carry pressure, faces with
        ``aperture >= aperture_min`` velocity.
    face_weights : str
        Weight of an open face's velocity in its flux (:data:`FACE_WEIGHTS`).
    closed : tuple of 3 numpy.ndarray of bool, or None
        Faces that carry no velocity whatever their aperture, arrays of the face-node
        shape: those whose centre lies inside a sphere (``cut_cells(solid_faces=
        "closed")``, the default), or None (none closed).
    samples : int or None
        Sub-samples per cell edge of sampled counts; None: the data are fractions.

    Examples
    --------
    One cell of 8 samples with 2 solid, its x faces of 4 samples with 1 and 4 solid:

    >>> flat = np.zeros((1, 1, 2), np.uint8), np.zeros((1, 2, 1), np.uint8)
    >>> cut = CutCells(np.array([[[2]]], np.uint8),
    ...                (np.array([[[1]], [[4]]], np.uint8), *flat), samples=2)
    >>> float(cut.volume[0, 0, 0]), cut.apertures[0].ravel().tolist()
    (0.75, [0.75, 0.0])
    >>> [w.ravel().tolist() for w in cut.open_apertures()][0]
    [1.0, 0.0]
    """

    volume_data: np.ndarray
    aperture_data: tuple[np.ndarray, np.ndarray, np.ndarray]
    phi_min: float = PHI_MIN
    aperture_min: float = APERTURE_MIN
    face_weights: str = "midpoint"
    closed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    samples: int | None = None

    def __post_init__(self) -> None:
        if self.face_weights not in FACE_WEIGHTS:
            raise ValueError(f"unknown face_weights {self.face_weights!r}; choose from "
                             f"{list(FACE_WEIGHTS)}")
        if self.closed is not None and (len(self.closed) != 3 or any(
                np.shape(c) != np.shape(a)
                for c, a in zip(self.closed, self.aperture_data, strict=True))):
            raise ValueError("closed faces must have the shapes of the apertures, got "
                             f"{[np.shape(c) for c in self.closed]}")
        if self.samples is not None:
            if int(self.samples) < 1:
                raise ValueError(f"samples must be >= 1, got {self.samples!r}")
            arrays = (self.volume_data, *self.aperture_data)
            if any(np.asarray(a).dtype.kind != "u" for a in arrays):
                raise ValueError("with samples, the data are unsigned solid-sample counts")

    def _table(self, per_entry_power: int) -> np.ndarray:
        return _fraction_table(int(self.samples) ** per_entry_power)

    @property
    def shape(self) -> tuple[int, ...]:
        """Cell-grid shape."""
        return tuple(np.shape(self.volume_data))

    @property
    def volume(self) -> np.ndarray:
        """Fluid volume fraction of each cell, in [0, 1] (float32 from counts)."""
        if self.samples is None:
            return np.asarray(self.volume_data)
        return self._table(3)[self.volume_data]

    @property
    def apertures(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fluid area fraction of each face, per component, in [0, 1] (float32 from
        counts)."""
        if self.samples is None:
            return tuple(np.asarray(a) for a in self.aperture_data)  # type: ignore[return-value]
        table = self._table(2)
        return tuple(table[a] for a in self.aperture_data)  # type: ignore[return-value]

    def _at_least(self, data: np.ndarray, power: int, threshold: float) -> np.ndarray:
        # the comparison of the float32 fractions, made once per possible count
        if self.samples is None:
            return np.asarray(data) >= threshold
        return (self._table(power) >= threshold)[data]

    @property
    def fluid(self) -> np.ndarray:
        """Cells that carry a pressure unknown (before connectivity)."""
        return self._at_least(self.volume_data, 3, self.phi_min)

    def open_faces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Faces that can carry a velocity unknown (bool, per component): aperture at
        least ``aperture_min`` and not ``closed``."""
        closed = self.closed or (None, None, None)
        out = []
        for data, shut in zip(self.aperture_data, closed, strict=True):
            open_face = self._at_least(data, 2, self.aperture_min)
            if shut is not None:
                open_face &= ~shut
            out.append(open_face)
        return tuple(out)  # type: ignore[return-value]

    def open_apertures(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flux weights of the faces (float32): 0 where not :meth:`open_faces`, else the
        aperture (``face_weights = "aperture"``) or 1 (``"midpoint"``)."""
        keep_area = self.face_weights == "aperture"
        out = []
        for d, open_face in enumerate(self.open_faces()):
            w = np.where(open_face, self.apertures[d], 0.0) if keep_area else open_face
            out.append(w.astype(np.float32))
        return tuple(out)  # type: ignore[return-value]

    def flux_weights(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What :func:`flowup.flow.mac.assemble` takes as ``apertures``: the bool
        :meth:`open_faces` with midpoint weights (all 1), else :meth:`open_apertures`."""
        if self.face_weights == "midpoint":
            return self.open_faces()
        return self.open_apertures()


def cut_cells(surface, samples: int = SAMPLES, phi_min: float = PHI_MIN,
              aperture_min: float = APERTURE_MIN, face_weights: str = "midpoint",
              solid_faces: str = "closed") -> CutCells:
    """Cell and face fluid fractions of a :class:`~flowup.flow.subvoxel.SphereSurface`.

    Parameters
    ----------
    surface : SphereSurface
        Spheres in the voxel coordinates of the grid (periodic or clipped to a box).
    samples : int
        Sub-samples per cell edge (``samples^3`` per cell, ``samples^2`` per face).
    phi_min, aperture_min, face_weights
        As in :class:`CutCells`.
    solid_faces : str
        Open faces whose centre lies inside a sphere (:data:`SOLID_FACES`): ``"closed"``
        (default) or ``"wall"`` (the earlier scheme, docs/flow.md "Closed faces").

    Returns
    -------
    CutCells
    """
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples!r}")
    check_solid_faces(solid_faces)
    if not (0.0 < phi_min <= 1.0 and 0.0 < aperture_min <= 1.0):
        raise ValueError(f"need 0 < phi_min, aperture_min <= 1, got {phi_min!r}, "
                         f"{aperture_min!r}")
    shape = tuple(int(s) for s in surface.shape)
    periodic = bool(surface.periodic)
    kw = dict(periodic=periodic, box_lo=surface.box_lo, box_hi=surface.box_hi,
              spacing=surface.spacing)
    volume = solid_samples(surface.centres, surface.radii, shape, None, samples, **kw)
    aps, closed = [], []
    for d in range(3):
        gshape = list(shape)
        if not periodic:
            gshape[d] += 1
        aps.append(solid_samples(surface.centres, surface.radii, tuple(gshape), d,
                                 samples, **kw))
        if solid_faces == "closed":
            closed.append(surface.inside_nodes(d, tuple(gshape)))
    return CutCells(volume, tuple(aps), float(phi_min), float(aperture_min), face_weights,
                    tuple(closed) if closed else None, samples=int(samples))


def boundary_options(boundary: str, fluid: np.ndarray, surface=None,
                     **cut_options: float | str) -> tuple[np.ndarray, dict]:
    """The solve's fluid mask and solver keywords of a ``flow.boundary``.

    ``staircase`` (or no ``surface``): the rule-I mask, no keywords. ``subvoxel``: the same
    mask and ``surface=``. ``cutcell``: the cut-cell pressure mask of :func:`cut_cells`
    (``cut_options``: ``samples``, ``phi_min``, ``aperture_min``, ``face_weights``,
    ``solid_faces``) and
    ``surface=``, ``cut=``. The workflow, ``flowup permeability`` and the benchmarks all
    go through here.

    >>> mask = np.ones((2, 2, 2), dtype=bool)
    >>> boundary_options("staircase", mask)[1]
    {}
    """
    if boundary not in ("staircase", "subvoxel", "cutcell"):
        raise ValueError(f"unknown flow.boundary {boundary!r}")
    if boundary == "staircase" or surface is None:
        return fluid, {}
    if boundary == "subvoxel":
        return fluid, {"surface": surface}
    cut = cut_cells(surface, **cut_options)
    return cut.fluid, {"surface": surface, "cut": cut}


def sampled_fraction(centres: np.ndarray, radii: np.ndarray, shape: tuple[int, int, int],
                     d: int | None, samples: int, **geometry: Any) -> np.ndarray:
    """Fluid fraction of cells (``d`` None) or faces of component ``d``, sampled:
    ``1 - solid / samples^n`` of :func:`solid_samples` (``n`` = 3 for cells, 2 for faces)
    as float32, shape ``shape``; ``geometry``: its ``periodic``, ``box_lo``, ``box_hi``,
    ``spacing``.

    A sphere of radius 0.5 on the far corner of cell (0, 0, 0) covers 4 of its 64 samples
    (the exact fraction is 1 - pi / 48 = 0.9346):

    >>> corner = np.array([[1.0, 1.0, 1.0]])
    >>> float(sampled_fraction(corner, [0.5], (2, 2, 2), None, 4)[0, 0, 0])
    0.9375
    """
    counts = solid_samples(centres, radii, shape, d, samples, **geometry)
    return _fraction_table(int(samples) ** (3 if d is None else 2))[counts]


def solid_samples(
    centres: np.ndarray,
    radii: np.ndarray,
    shape: tuple[int, int, int],
    d: int | None,
    samples: int,
    periodic: bool = False,
    box_lo: tuple[float, float, float] = (0.0, 0.0, 0.0),
    box_hi: tuple[float, float, float] | None = None,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> np.ndarray:
    """Number of solid samples of each cell (``d`` None) or face of component ``d``.

    Cell ``(i, j, k)`` is sampled at ``(i + (a + 1/2)/s, ...)``, ``a = 0 .. s-1``, on
    every axis; a face of component ``d`` at index ``m`` at ``x_d = m`` and the same
    sub-grid across. A sample is solid if it lies inside (or on) a sphere and inside the
    box ``box_lo .. box_hi`` (non-periodic); spheres and samples wrap when periodic.

    Parameters
    ----------
    centres, radii : numpy.ndarray
        Spheres in voxel units (``radii`` in the unit of ``spacing``).
    shape : tuple of int
        Cell shape, or face-node shape of component ``d``.
    d : int or None
        Face component, or None for cells.
    samples : int
        Sub-samples per cell edge.
    periodic, box_lo, box_hi, spacing
        As in :class:`~flowup.flow.subvoxel.SphereSurface`.

    Returns
    -------
    numpy.ndarray of unsigned int, shape ``shape``
        In ``0 .. samples^3`` (cells) or ``0 .. samples^2`` (faces), of the smallest
        unsigned type that holds them (uint8 up to 6 samples for cells, 15 for faces).
    """
    s = int(samples)
    shape = tuple(int(x) for x in shape)
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    r = np.asarray(radii, dtype=float).reshape(-1)
    sp = np.asarray(spacing, dtype=float).reshape(3)
    k = np.array([1 if j == d else s for j in range(3)])
    fine = tuple(int(shape[j] * k[j]) for j in range(3))
    # sample coordinate along j: (I + off_j) / k_j (I the fine index)
    off = np.array([0.0 if j == d else 0.5 for j in range(3)])
    hi = np.asarray(shape if box_hi is None else box_hi, dtype=float)
    lo = np.asarray(box_lo, dtype=float)
    n2 = fine[2]
    # Each sphere covers an interval of samples on every sample column along axis 2. The
    # columns are a difference array: +1 where an interval starts, -1 one past its end,
    # so the running sum counts the spheres over a sample (overlaps make a union). This
    # touches each column once per sphere instead of every sample of its bounding box.
    # Axis 2 comes first in memory: the running sum is then one vectorised addition of
    # whole sample planes per step (numpy's cumsum is a scalar loop, 13x slower here).
    ncols = fine[0] * fine[1]
    cover = np.zeros((n2 + 1, ncols), dtype=np.int8)
    flat = cover.reshape(-1)
    if c.shape[0]:
        first = np.ceil((c - r[:, None] / sp) * k - off).astype(np.int64)
        last = np.floor((c + r[:, None] / sp) * k - off).astype(np.int64)
        width = np.maximum(last - first + 1, 0)
        if periodic:
            z_lo, z_hi = 0, n2 - 1
        else:
            z_lo = max(0, int(np.ceil(lo[2] * k[2] - off[2])))
            z_hi = min(n2 - 1, int(np.floor(hi[2] * k[2] - off[2])))
        key = width[:, 0] * 1_000_000 + width[:, 1]
        for kv in np.unique(key):
            sel = np.flatnonzero(key == kv)
            w0, w1 = (int(v) for v in width[sel[0], :2])
            if w0 == 0 or w1 == 0:
                continue
            per = max(1, _CHUNK // (w0 * w1))
            for s0 in range(0, sel.size, per):
                idx = sel[s0 : s0 + per]
                i0 = first[idx, 0, None] + np.arange(w0)[None, :]
                i1 = first[idx, 1, None] + np.arange(w1)[None, :]
                x0, x1 = (i0 + off[0]) / k[0], (i1 + off[1]) / k[1]
                dx = (x0 - c[idx, 0, None]) * sp[0]
                dy = (x1 - c[idx, 1, None]) * sp[1]
                rem = ((r[idx] ** 2)[:, None, None] - (dx * dx)[:, :, None]
                       - (dy * dy)[:, None, :])
                ok = rem >= 0
                if periodic:
                    i0, i1 = np.mod(i0, fine[0]), np.mod(i1, fine[1])
                else:
                    ok0 = (i0 >= 0) & (i0 < fine[0]) & (x0 >= lo[0]) & (x0 <= hi[0])
                    ok1 = (i1 >= 0) & (i1 < fine[1]) & (x1 >= lo[1]) & (x1 <= hi[1])
                    ok &= ok0[:, :, None] & ok1[:, None, :]
                m, p, q = np.nonzero(ok)
                half = np.sqrt(rem[m, p, q]) / sp[2]  # half chord along axis 2, voxels
                cz = c[idx[m], 2]
                a = np.ceil((cz - half) * k[2] - off[2]).astype(np.int64)
                b = np.floor((cz + half) * k[2] - off[2]).astype(np.int64)
                base = i0[m, p] * fine[1] + i1[m, q]  # the sample column
                if periodic:
                    length = np.minimum(b - a + 1, n2)
                    a = np.mod(a, n2)
                    b = a + length - 1
                    wrap = (length > 0) & (b >= n2)  # the rest restarts at sample 0
                    starts = np.concatenate([a * ncols + base, base[wrap]])
                    ends = np.concatenate([(np.minimum(b, n2 - 1) + 1) * ncols + base,
                                           (b[wrap] - n2 + 1) * ncols + base[wrap]])
                    keep = np.concatenate([length > 0, np.ones(int(wrap.sum()), bool)])
                else:
                    a, b = np.maximum(a, z_lo), np.minimum(b, z_hi)
                    starts, ends, keep = a * ncols + base, (b + 1) * ncols + base, a <= b
                # int8 operands: numpy's fast path of ufunc.at (30x the Python-int one)
                np.add.at(flat, starts[keep], np.int8(1))
                np.add.at(flat, ends[keep], np.int8(-1))
    counts = np.empty(shape, dtype=_count_dtype(int(k.prod())))
    running = np.zeros(ncols, dtype=np.int8)  # spheres over each sample of the plane
    layer = np.zeros(ncols, dtype=np.uint8)  # solid samples of the current cell layer
    for z in range(n2):
        running += cover[z]
        np.add(layer, running > 0, out=layer, casting="unsafe")
        if (z + 1) % k[2] == 0:  # a cell layer along axis 2 is complete
            # sum the k0 sample rows of each cell (contiguous rows), then its k1 columns
            # by strided additions (a reduction over a short inner axis is slow)
            rows = layer.reshape(shape[0], k[0], fine[1]).sum(axis=1, dtype=np.int32)
            cell = rows[:, 0 :: k[1]].copy()
            for j in range(1, int(k[1])):
                cell += rows[:, j :: k[1]]
            counts[:, :, z // k[2]] = cell
            layer[:] = 0
    del cover, flat, running, layer
    return counts
