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
* **velocity unknowns** on every face with ``a >= a_min`` between two pressure cells;
  the unknown is the velocity at the face centre and its flux through the face is the
  midpoint rule, ``u`` per unit face area (``face_weights = "midpoint"``, default), so
  the apertures only decide which faces and cells exist;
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

_CHUNK = 1 << 19


@dataclass(frozen=True)
class CutCells:
    """Fluid fractions of the cells and faces of a grid (cut-cell continuity).

    Attributes
    ----------
    volume : numpy.ndarray of float32, shape ``shape``
        Fluid volume fraction of each cell, in [0, 1].
    apertures : tuple of 3 numpy.ndarray of float32
        Fluid area fraction of each face of component ``d``, arrays of the face-node
        shape (``shape`` with ``n_d + 1`` along ``d``, ``n_d`` when periodic), in [0, 1].
    phi_min, aperture_min : float
        Thresholds: cells with ``volume >= phi_min`` carry pressure, faces with
        ``aperture >= aperture_min`` velocity.
    face_weights : str
        Weight of an open face's velocity in its flux (:data:`FACE_WEIGHTS`).
    """

    volume: np.ndarray
    apertures: tuple[np.ndarray, np.ndarray, np.ndarray]
    phi_min: float = PHI_MIN
    aperture_min: float = APERTURE_MIN
    face_weights: str = "midpoint"

    def __post_init__(self) -> None:
        if self.face_weights not in FACE_WEIGHTS:
            raise ValueError(f"unknown face_weights {self.face_weights!r}; choose from "
                             f"{list(FACE_WEIGHTS)}")

    @property
    def fluid(self) -> np.ndarray:
        """Cells that carry a pressure unknown (before connectivity)."""
        return self.volume >= self.phi_min

    def open_apertures(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flux weights of the faces: 0 below ``aperture_min``, else the aperture
        (``face_weights = "aperture"``) or 1 (``"midpoint"``)."""
        keep_area = self.face_weights == "aperture"
        return tuple(np.where(a >= self.aperture_min, a if keep_area else 1.0, 0.0)
                     .astype(np.float32) for a in self.apertures)  # type: ignore[return-value]


def cut_cells(surface, samples: int = SAMPLES, phi_min: float = PHI_MIN,
              aperture_min: float = APERTURE_MIN, face_weights: str = "midpoint",
              ) -> CutCells:
    """Cell and face fluid fractions of a :class:`~flowup.flow.subvoxel.SphereSurface`.

    Parameters
    ----------
    surface : SphereSurface
        Spheres in the voxel coordinates of the grid (periodic or clipped to a box).
    samples : int
        Sub-samples per cell edge (``samples^3`` per cell, ``samples^2`` per face).
    phi_min, aperture_min, face_weights
        As in :class:`CutCells`.

    Returns
    -------
    CutCells
    """
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples!r}")
    if not (0.0 < phi_min <= 1.0 and 0.0 < aperture_min <= 1.0):
        raise ValueError(f"need 0 < phi_min, aperture_min <= 1, got {phi_min!r}, "
                         f"{aperture_min!r}")
    shape = tuple(int(s) for s in surface.shape)
    periodic = bool(surface.periodic)
    kw = dict(periodic=periodic, box_lo=surface.box_lo, box_hi=surface.box_hi,
              spacing=surface.spacing)
    volume = sampled_fraction(surface.centres, surface.radii, shape, None, samples, **kw)
    aps = []
    for d in range(3):
        gshape = list(shape)
        if not periodic:
            gshape[d] += 1
        aps.append(sampled_fraction(surface.centres, surface.radii, tuple(gshape), d,
                                    samples, **kw))
    return CutCells(volume, tuple(aps), float(phi_min), float(aperture_min), face_weights)


def boundary_options(boundary: str, fluid: np.ndarray, surface=None,
                     **cut_options: float | str) -> tuple[np.ndarray, dict]:
    """The solve's fluid mask and solver keywords of a ``flow.boundary``.

    ``staircase`` (or no ``surface``): the rule-I mask, no keywords. ``subvoxel``: the same
    mask and ``surface=``. ``cutcell``: the cut-cell pressure mask of :func:`cut_cells`
    (``cut_options``: ``samples``, ``phi_min``, ``aperture_min``, ``face_weights``) and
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


def sampled_fraction(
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
    """Fluid fraction of cells (``d`` None) or faces of component ``d``, sampled.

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
    numpy.ndarray of float32, shape ``shape``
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
    solid = np.zeros(fine, dtype=bool)
    flat = solid.reshape(-1)
    strides = np.array([fine[1] * fine[2], fine[2], 1], dtype=np.int64)
    hi = np.asarray(shape if box_hi is None else box_hi, dtype=float)
    lo = np.asarray(box_lo, dtype=float)
    if c.shape[0]:
        # fine-index range of each sphere along each axis
        first = np.ceil((c - r[:, None] / sp) * k - off).astype(np.int64)
        last = np.floor((c + r[:, None] / sp) * k - off).astype(np.int64)
        width = np.maximum(last - first + 1, 0)
        key = width[:, 0] * 100_000_000 + width[:, 1] * 10_000 + width[:, 2]
        for kv in np.unique(key):
            sel = np.flatnonzero(key == kv)
            w = width[sel[0]]
            if np.any(w == 0):
                continue
            per = max(1, _CHUNK // int(w.prod()))
            for s0 in range(0, sel.size, per):
                idx = sel[s0 : s0 + per]
                d2 = np.zeros((idx.size, *w))
                lin = np.zeros((idx.size, *w), dtype=np.int64)
                valid = np.ones((idx.size, *w), dtype=bool)
                for j in range(3):
                    cells = first[idx, j, None] + np.arange(w[j])[None, :]
                    x = (cells + off[j]) / k[j]  # voxel coordinate of the samples
                    dist = (x - c[idx, j, None]) * sp[j]
                    view = [slice(None), None, None, None]
                    view[j + 1] = slice(None)
                    d2 += (dist * dist)[tuple(view)]
                    if periodic:
                        cj = np.mod(cells, fine[j])
                    else:
                        ok = (cells >= 0) & (cells < fine[j]) & (x >= lo[j]) & (x <= hi[j])
                        valid &= ok[tuple(view)]
                        cj = np.clip(cells, 0, fine[j] - 1)
                    lin += (cj * strides[j])[tuple(view)]
                hit = valid & (d2 <= (r[idx] ** 2)[:, None, None, None])
                flat[lin[hit]] = True
    blocks = solid.reshape(shape[0], k[0], shape[1], k[1], shape[2], k[2])
    frac = 1.0 - blocks.sum(axis=(1, 3, 5), dtype=np.int32) / float(k.prod())
    return frac.astype(np.float32)
