"""Geometry of sphere packings: overlap-corrected solid volume, porosity, contacts.

The solid is the union of the balls inside the box. Its volume is computed as

    V_union = sum V_p - sum_{pairs} V_lens(i, j) - sum_{p, faces} V_cap(p, face)

which is exact when no point lies in three spheres at once (pairwise overlaps; DEM overlaps
are ~1e-3 of a radius, so triple intersections are negligible) and when no sphere crosses
two walls at the same point (a corner/edge correction of the same order is dropped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def contact_pairs(
    positions: np.ndarray, radii: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of overlapping spheres (``d < r_i + r_j``).

    Parameters
    ----------
    positions : array (N, 3)
        Centroids, m.
    radii : array (N,)
        Radii, m.

    Returns
    -------
    i, j : int arrays (M,)
        Indices with ``i < j``.
    d : float array (M,)
        Centre distances, m.
    """
    pos = np.asarray(positions, float)
    rad = np.asarray(radii, float)
    if rad.size < 2:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty, np.empty(0)
    from scipy.spatial import cKDTree  # here: readers of DEM snapshots skip scipy.spatial

    tree = cKDTree(pos)
    pairs = tree.query_pairs(2.0 * float(rad.max()), output_type="ndarray")
    if pairs.size == 0:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty, np.empty(0)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(pos[i] - pos[j], axis=1)
    keep = d < rad[i] + rad[j]
    return i[keep], j[keep], d[keep]


def lens_volume(r1: np.ndarray, r2: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Volume of the intersection of two balls (radii ``r1``, ``r2``, distance ``d``), m^3.

    Zero for ``d >= r1 + r2``; the smaller ball's volume when one contains the other.
    """
    r1, r2, d = np.broadcast_arrays(*(np.asarray(a, float) for a in (r1, r2, d)))
    out = np.zeros(r1.shape)
    inside = d <= np.abs(r1 - r2)
    out[inside] = 4.0 / 3.0 * np.pi * np.minimum(r1, r2)[inside] ** 3
    part = (~inside) & (d < r1 + r2)
    a, b, c = r1[part], r2[part], d[part]
    out[part] = (
        np.pi * (a + b - c) ** 2 * (c**2 + 2 * c * b - 3 * b**2 + 2 * c * a + 6 * a * b - 3 * a**2)
        / (12.0 * c)
    )
    return out


def cap_volume(r: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Volume of a cap of height ``h`` (clipped to [0, 2r]) of a ball of radius ``r``, m^3."""
    r = np.asarray(r, float)
    h = np.clip(np.asarray(h, float), 0.0, 2.0 * r)
    return np.pi * h**2 * (3.0 * r - h) / 3.0


@dataclass(frozen=True)
class SolidVolume:
    """Solid volume of a packing in its box.

    Attributes
    ----------
    box_volume : float
        m^3.
    sphere_volume : float
        ``sum V_p``, m^3 (overlaps counted twice, parts outside the box included).
    overlap_volume : float
        ``sum V_lens`` over overlapping pairs, m^3.
    outside_volume : float
        Parts of spheres beyond the walls, m^3.
    union_volume : float
        Solid volume inside the box, m^3.
    """

    box_volume: float
    sphere_volume: float
    overlap_volume: float
    outside_volume: float
    union_volume: float

    @property
    def porosity(self) -> float:
        """``1 - V_union / V_box``."""
        return 1.0 - self.union_volume / self.box_volume

    @property
    def nominal_porosity(self) -> float:
        """``1 - sum V_p / V_box`` (no overlap correction)."""
        return 1.0 - self.sphere_volume / self.box_volume

    @property
    def overlap_fraction(self) -> float:
        """Overlap volume as a fraction of the box (the paper: ~0.01 %)."""
        return self.overlap_volume / self.box_volume


def solid_volume(positions: np.ndarray, radii: np.ndarray, box_lo: np.ndarray,
                 box_hi: np.ndarray) -> SolidVolume:
    """Overlap- and wall-corrected solid volume of spheres in the box ``[box_lo, box_hi]``.

    Parameters
    ----------
    positions : array (N, 3)
        Centroids, m.
    radii : array (N,)
        Radii, m.
    box_lo, box_hi : array (3,)
        Inner faces of the walls, m.

    Examples
    --------
    Three spheres of radius 1 mm in a 4 mm cube: two 1 mm apart share a lens of
    5 pi r^3 / 12 (counted once), the third is centred on the wall z = 0 (half of it is
    outside the box):

    >>> import numpy as np
    >>> r = 1e-3
    >>> centres = np.array([[1.5e-3, 2e-3, 2e-3], [2.5e-3, 2e-3, 2e-3], [2e-3, 2e-3, 0.0]])
    >>> sv = solid_volume(centres, np.full(3, r), np.zeros(3), np.full(3, 4e-3))
    >>> round(sv.union_volume / (np.pi * r**3), 6), round(3 * 4 / 3 - 5 / 12 - 2 / 3, 6)
    (2.916667, 2.916667)
    """
    pos = np.asarray(positions, float)
    rad = np.asarray(radii, float)
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    v_box = float(np.prod(hi - lo))
    v_sph = float(np.sum(4.0 / 3.0 * np.pi * rad**3))
    i, j, d = contact_pairs(pos, rad)
    v_lens = float(np.sum(lens_volume(rad[i], rad[j], d)))
    out = 0.0
    for k in range(3):
        out += float(np.sum(cap_volume(rad, rad - (pos[:, k] - lo[k]))))
        out += float(np.sum(cap_volume(rad, rad - (hi[k] - pos[:, k]))))
    return SolidVolume(v_box, v_sph, v_lens, out, v_sph - v_lens - out)


def spheres_outside(positions: np.ndarray, box_lo: np.ndarray, box_hi: np.ndarray) -> int:
    """Spheres whose centre lies outside the box between the walls: spheres a wall has
    lost (LIGGGHTS pushes a sphere through a mesh wall once its centre crosses it).

    >>> spheres_outside(np.array([[0.5, 0.5, 0.5], [-0.1, 0.5, 0.5]]), np.zeros(3), np.ones(3))
    1
    """
    p = np.asarray(positions, dtype=float)
    return int(np.count_nonzero(((p < box_lo) | (p > box_hi)).any(axis=1)))


def porosity(positions: np.ndarray, radii: np.ndarray, box_lo: np.ndarray,
             box_hi: np.ndarray) -> float:
    """Overlap-corrected porosity ``1 - V_union / V_box`` (see :func:`solid_volume`)."""
    return solid_volume(positions, radii, box_lo, box_hi).porosity


def coordination_number(positions: np.ndarray, radii: np.ndarray) -> float:
    """Mean sphere-sphere coordination ``2 N_contacts / N`` (wall contacts excluded), 1."""
    rad = np.asarray(radii)
    if rad.size == 0:
        return 0.0
    i, _, _ = contact_pairs(positions, rad)
    return 2.0 * i.size / rad.size


def monte_carlo_solid_fraction(positions: np.ndarray, radii: np.ndarray, box_lo: np.ndarray,
                               box_hi: np.ndarray, n_points: int,
                               rng: np.random.Generator) -> tuple[float, float]:
    """Monte Carlo estimate of the solid fraction of the box (for checks).

    Returns
    -------
    fraction, standard_error : float
    """
    pos = np.asarray(positions, float)
    rad = np.asarray(radii, float)
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    pts = rng.uniform(lo, hi, size=(int(n_points), 3))
    from scipy.spatial import cKDTree

    tree = cKDTree(pos)
    hit = np.zeros(len(pts), dtype=bool)
    for k, cand in enumerate(tree.query_ball_point(pts, float(rad.max()))):
        if cand:
            c = np.asarray(cand)
            hit[k] = bool(np.any(np.sum((pos[c] - pts[k]) ** 2, axis=1) <= rad[c] ** 2))
    f = float(hit.mean())
    return f, float(np.sqrt(f * (1.0 - f) / len(pts)))

