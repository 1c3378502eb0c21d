"""Initial "hard-core random" packing of overlapping spheres (paper §2.2, eq. 6).

Pure numerics: radii from the log-linear distribution, centroids uniform in the box inset by
the mean radius on every face, spheres added until the *nominal* porosity
``1 - sum(V_p) / V_box`` reaches the target. Overlaps are allowed (the DEM relaxation
removes them); only coincident centroids are rejected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Packing:
    """A generated sphere packing.

    Attributes
    ----------
    positions : numpy.ndarray
        (N, 3) centroids, m.
    radii : numpy.ndarray
        (N,) radii, m.
    box_lo, box_hi : numpy.ndarray
        (3,) corners of the box, m.
    nominal_porosity : float
        ``1 - sum(4/3 pi r^3) / V_box`` (overlaps counted twice), 1.
    """

    positions: np.ndarray
    radii: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    nominal_porosity: float

    @property
    def n(self) -> int:
        return int(self.radii.size)


def loglinear_radii(rng: np.random.Generator, n: int, rmin: float, rmax: float) -> np.ndarray:
    """Radii ``r = rmin (rmax/rmin)^beta``, ``beta ~ U(0, 1)`` (paper eq. 6).

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    n : int
        Number of radii.
    rmin, rmax : float
        Smallest and largest radius, m.
    """
    beta = rng.uniform(0.0, 1.0, size=n)
    return rmin * (rmax / rmin) ** beta


def loglinear_cdf(r: np.ndarray, rmin: float, rmax: float) -> np.ndarray:
    """CDF of the log-linear radius distribution, ``ln(r/rmin) / ln(rmax/rmin)`` in [0, 1]."""
    r = np.asarray(r, dtype=float)
    return np.clip(np.log(r / rmin) / np.log(rmax / rmin), 0.0, 1.0)


def loglinear_mean_volume(rmin: float, rmax: float) -> float:
    """Expected sphere volume of the log-linear distribution, m^3."""
    k = np.log(rmax / rmin)
    return float(4.0 / 3.0 * np.pi * (rmax**3 - rmin**3) / (3.0 * k))


def loglinear_mean_radius(rmin: float, rmax: float) -> float:
    """Expected radius of the log-linear distribution, m."""
    return float((rmax - rmin) / np.log(rmax / rmin))


def generate_packing(
    box_length: float,
    rmin: float,
    rmax: float,
    porosity: float,
    seed: int,
    radius_scale: float = 1.0,
) -> Packing:
    """Draw spheres into the cube ``[0, box_length]^3`` until the nominal porosity is reached.

    Parameters
    ----------
    box_length : float
        Edge of the cube, m.
    rmin, rmax : float
        Radius range before scaling, m.
    porosity : float
        Target nominal porosity ``1 - sum(V_p)/V_box`` (in (0, 1)); spheres are added one at
        a time and the first sphere that brings the nominal porosity to or below the target
        is the last one.
    seed : int
        Seed of the numpy Generator (the result is a pure function of the arguments).
    radius_scale : float, optional
        Factor on ``rmin`` and ``rmax`` (case C: ``2**(-1/3)``).

    Returns
    -------
    Packing
    """
    if not 0.0 < porosity < 1.0:
        raise ValueError(f"porosity must be in (0, 1), got {porosity}")
    if not 0.0 < rmin < rmax:
        raise ValueError(f"need 0 < rmin < rmax, got {rmin}, {rmax}")
    lo_r, hi_r = rmin * radius_scale, rmax * radius_scale
    rng = np.random.default_rng(seed)
    v_box = box_length**3
    target_solid = (1.0 - porosity) * v_box
    # draw in batches (a pure function of the seed either way); trim at the crossing
    expected = int(target_solid / loglinear_mean_volume(lo_r, hi_r))
    batch = max(64, int(1.2 * expected) + 64)
    radii = np.empty(0)
    while True:
        radii = np.concatenate([radii, loglinear_radii(rng, batch, lo_r, hi_r)])
        vol = np.cumsum(4.0 / 3.0 * np.pi * radii**3)
        if vol[-1] >= target_solid:
            break
    n = int(np.searchsorted(vol, target_solid)) + 1
    radii = radii[:n]
    inset = loglinear_mean_radius(lo_r, hi_r)
    if 2 * inset >= box_length:
        raise ValueError("box too small for the radii")
    pos = rng.uniform(inset, box_length - inset, size=(n, 3))
    # hard core: no two centroids coincide (redraw exact duplicates; practically never)
    while True:
        _, first = np.unique(pos, axis=0, return_index=True)
        dup = np.setdiff1d(np.arange(n), first)
        if dup.size == 0:
            break
        pos[dup] = rng.uniform(inset, box_length - inset, size=(dup.size, 3))
    nominal = 1.0 - float(np.sum(4.0 / 3.0 * np.pi * radii**3)) / v_box
    return Packing(
        positions=pos,
        radii=radii,
        box_lo=np.zeros(3),
        box_hi=np.full(3, float(box_length)),
        nominal_porosity=nominal,
    )


def estimate_memory_mb(dem: dict, ranks: int = 1) -> int:
    """Scheduler reservation of one LIGGGHTS level job, MB (generous; measured ~75 MB RSS
    per rank at 1 200 spheres).

    Parameters
    ----------
    dem : dict
        Resolved ``dem`` config section (``box_length`` [m], ``rmin``, ``rmax`` [m],
        ``radius_scale``, ``initial_porosity``).
    ranks : int
        MPI ranks of the job.
    """
    scale = float(dem.get("radius_scale", 1.0))
    mean_volume = loglinear_mean_volume(dem["rmin"] * scale, dem["rmax"] * scale)
    n = (1.0 - dem["initial_porosity"]) * dem["box_length"] ** 3 / mean_volume
    # ~20 kB per sphere (neighbour lists, contact history) per rank, plus the interpreter
    return int(300 + ranks * (150 + 0.02 * n))
