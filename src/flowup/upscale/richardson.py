"""Discretization error of K from solves at two (or three) resolutions (pure numerics).

For a quantity that converges as ``K(h) = K0 + C h^p + ...`` in the voxel size ``h``, two
solves with ``h_coarse = r h_fine`` give Richardson's estimate

    K_R = K_fine + (K_fine - K_coarse) / (r^p - 1),

and the difference ``K_R - K_fine`` estimates the discretization error left in the fine
solve.  Roache's grid convergence index ``GCI = F_s |K_fine - K_coarse| / |K_fine| /
(r^p - 1)`` (``F_s = 3`` for two grids, 1.25 when the order was observed on three) is the
conservative relative band.  With three resolutions the order itself can be observed
(:func:`observed_order`, the fixed-point form of Celik et al. 2008, J. Fluids Eng. 130).

Voxelized sphere packings do not converge smoothly: rule I changes the geometry itself
with ``h`` (porosity and throat sizes fluctuate), so the assumed order is a modelling
choice; ``docs/upscale.md`` records the study behind the default.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["RichardsonEstimate", "observed_order", "richardson"]

TWO_GRID_SAFETY = 3.0
THREE_GRID_SAFETY = 1.25


@dataclass(frozen=True)
class RichardsonEstimate:
    """Richardson extrapolation of a (tensor) quantity from a coarse and a fine solve.

    Attributes
    ----------
    coarse, fine : numpy.ndarray
        The two solutions, same shape and units (e.g. K, m^2/(Pa s)).
    extrapolated : numpy.ndarray
        ``fine + (fine - coarse) / (ratio^order - 1)``, same units.
    error_fine : numpy.ndarray
        ``extrapolated - fine``: estimated discretization error of the fine solve, same units.
    relative_error_fine : numpy.ndarray
        ``error_fine / extrapolated`` (NaN where ``extrapolated`` is 0), 1.
    gci_fine : numpy.ndarray
        Grid convergence index of the fine solve (relative, with ``safety``), 1.
    ratio : float
        ``h_coarse / h_fine`` (> 1), 1.
    order : float
        Order ``p`` used, 1.
    safety : float
        Safety factor ``F_s`` in the GCI, 1.
    """

    coarse: np.ndarray
    fine: np.ndarray
    extrapolated: np.ndarray
    error_fine: np.ndarray
    relative_error_fine: np.ndarray
    gci_fine: np.ndarray
    ratio: float
    order: float
    safety: float


def _ratio_check(ratio: float) -> float:
    r = float(ratio)
    if not np.isfinite(r) or r <= 1.0:
        raise ValueError(f"ratio h_coarse/h_fine must be > 1, got {ratio}")
    return r


def richardson(coarse: np.ndarray, fine: np.ndarray, ratio: float, order: float,
               safety: float = TWO_GRID_SAFETY) -> RichardsonEstimate:
    """Richardson estimate from a coarse and a fine solution.

    Parameters
    ----------
    coarse, fine : array_like
        The quantity at voxel sizes ``h_coarse`` and ``h_fine`` (same shape, any units).
    ratio : float
        ``h_coarse / h_fine``, > 1 (need not be an integer), 1.
    order : float
        Assumed (or observed) order ``p`` of convergence in ``h``, > 0, 1.
    safety : float
        ``F_s`` of the grid convergence index (3 for two grids).

    Returns
    -------
    RichardsonEstimate

    Examples
    --------
    A second-order quantity ``K_h = 1 + 4 h^2`` at h = 0.1 and 0.05 extrapolates to 1:

    >>> est = richardson(1.04, 1.01, ratio=2.0, order=2)
    >>> round(float(est.extrapolated), 12), round(float(est.error_fine), 12)
    (1.0, -0.01)
    """
    c = np.array(coarse, dtype=float)
    f = np.array(fine, dtype=float)
    if c.shape != f.shape:
        raise ValueError(f"coarse {c.shape} and fine {f.shape} differ in shape")
    r = _ratio_check(ratio)
    p = float(order)
    if not np.isfinite(p) or p <= 0:
        raise ValueError(f"order must be > 0, got {order}")
    denom = r**p - 1.0
    ext = f + (f - c) / denom
    err = ext - f
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(ext != 0, err / ext, np.nan)
        gci = np.where(f != 0, float(safety) * np.abs(f - c) / np.abs(f) / denom, np.nan)
    return RichardsonEstimate(c, f, ext, err, rel, gci, r, p, float(safety))


def convergence_trend(coarse: float, medium: float, fine: float) -> str:
    """How three solutions at ``h_c > h_m > h_f`` approach each other: ``"oscillating"``
    (the differences change sign), ``"differences grow"`` or ``"monotone"`` (shrinking
    differences of one sign: only then is :func:`observed_order` an order).

    >>> convergence_trend(1.0, 1.5, 1.6), convergence_trend(1.0, 1.5, 1.4)
    ('monotone', 'oscillating')
    """
    e_cm, e_mf = float(medium) - float(coarse), float(fine) - float(medium)
    if e_cm * e_mf < 0:
        return "oscillating"
    return "differences grow" if abs(e_mf) > abs(e_cm) else "monotone"


def observed_order(coarse: float, medium: float, fine: float, ratio_cm: float,
                   ratio_mf: float, max_iter: int = 200, tol: float = 1e-12) -> float:
    """Observed order ``p`` from three solutions at ``h_c > h_m > h_f``.

    Solves ``p = |ln|e_cm / e_mf| + q(p)| / ln r_mf`` with ``q(p) = ln((r_mf^p - s) /
    (r_cm^p - s))``, ``s = sign(e_cm / e_mf)``, ``e_cm = coarse - medium``, ``e_mf =
    medium - fine`` (Celik et al. 2008); for a constant ratio ``q = 0``.

    Parameters
    ----------
    coarse, medium, fine : float
        The quantity at the three resolutions.
    ratio_cm, ratio_mf : float
        ``h_c / h_m`` and ``h_m / h_f``, both > 1.

    Returns
    -------
    float
        The order; NaN when the differences vanish or the iteration does not settle
        (oscillatory or no convergence: no order can be observed).
    """
    r21, r32 = _ratio_check(ratio_mf), _ratio_check(ratio_cm)
    e32, e21 = float(coarse) - float(medium), float(medium) - float(fine)
    if e21 == 0.0 or e32 == 0.0:
        return float("nan")
    s = float(np.sign(e32 / e21))
    ln_ratio = np.log(abs(e32 / e21))
    p = abs(ln_ratio) / np.log(r21)
    for _ in range(max_iter):
        num, den = r21**p - s, r32**p - s
        if num <= 0 or den <= 0:
            return float("nan")
        new = abs(ln_ratio + np.log(num / den)) / np.log(r21)
        if abs(new - p) < tol:
            return float(new)
        p = new
    return float("nan")
