"""Nested sphere removal (case D.r, paper §2.2.6).

One random order of the sphere ids (seeded) is drawn; removal set ``S`` is the first
``k_S`` ids of that order, with ``k_S`` the smallest count whose removal brings the
overlap-corrected porosity of the *first* snapshot to at least its target. Hence
``Pi_1 ⊂ Pi_2 ⊂ ...`` and the same ids are removed from every snapshot.
"""

from __future__ import annotations

import numpy as np

from flowup.dem.geometry import porosity


def removal_counts(positions: np.ndarray, radii: np.ndarray, box_lo: np.ndarray,
                   box_hi: np.ndarray, order: np.ndarray, targets: list[float]) -> list[int]:
    """Smallest prefix lengths of ``order`` whose removal reaches each target porosity.

    Parameters
    ----------
    positions, radii : arrays
        Snapshot spheres (m).
    box_lo, box_hi : arrays (3,)
        Box, m.
    order : int array (N,)
        Indices into the sphere arrays in removal order.
    targets : list of float
        Increasing target porosities, 1.
    """
    n = len(radii)

    def eta(k: int) -> float:
        keep = np.ones(n, dtype=bool)
        keep[order[:k]] = False
        return porosity(positions[keep], radii[keep], box_lo, box_hi)

    counts = []
    lo = 0
    for target in targets:
        if eta(n - 1) < target:
            raise ValueError(f"target porosity {target} cannot be reached by removing spheres")
        a, b = lo, n - 1  # eta(b) >= target; find smallest such k by bisection
        if eta(a) >= target:
            counts.append(a)
            continue
        while b - a > 1:
            mid = (a + b) // 2
            if eta(mid) >= target:
                b = mid
            else:
                a = mid
        counts.append(b)
        lo = b
    return counts


def nested_removal_sets(ids: np.ndarray, positions: np.ndarray, radii: np.ndarray,
                        box_lo: np.ndarray, box_hi: np.ndarray, targets: list[float],
                        seed: int) -> list[np.ndarray]:
    """Nested id sets whose removal gives the target porosities (see module doc).

    Returns
    -------
    list of int arrays
        Sphere ids of each set (sorted), ``sets[0] ⊂ sets[1] ⊂ ...``.
    """
    ids = np.asarray(ids)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(ids))
    counts = removal_counts(np.asarray(positions), np.asarray(radii), box_lo, box_hi, order,
                            list(targets))
    return [np.sort(ids[order[:k]]) for k in counts]
