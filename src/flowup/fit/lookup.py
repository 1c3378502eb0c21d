"""Conductivity look-up ``K(eta)`` from a fit-stage table (paper §5.4.3 "look-up table").

The table's (porosity, K) points are turned into a monotone function by

1. optionally restricting to one branch (``"L"``/``"U"``) and always to usable rows
   (converged, finite, positive);
2. averaging ``ln K`` over equal porosities;
3. enforcing ``ln K`` non-decreasing in ``eta`` (the physical trend) -- by isotonic
   regression (pool-adjacent-violators, ``monotone="isotonic"``, the default: hysteresis
   and solver noise make raw tables non-monotone) or by raising (``monotone="strict"``);
4. PCHIP interpolation in ``(eta, ln K)``, which preserves that monotonicity.

Outside ``[eta_min, eta_max]`` the policy ``extrapolation`` applies:

* ``"clamp"``: the value at the nearest end;
* ``"carman_kozeny"``: a power-law tail ``K_end (eta/eta_end)^alpha`` continuous at the
  end, with ``alpha`` the raw Carman-Kozeny exponent of the (monotonised) points unless
  given.

Each evaluation that leaves the data range emits a
:class:`PermeabilityExtrapolationWarning`.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy.interpolate import PchipInterpolator

from flowup.fit.carman_kozeny import (
    branch_labels,
    fit_power_law,
    mean_diagonal,
    solved_components,
    usable_rows,
)

Extrapolation = Literal["clamp", "carman_kozeny"]
EXTRAPOLATIONS = ("clamp", "carman_kozeny")


class PermeabilityExtrapolationWarning(UserWarning):
    """A look-up ``K(eta)`` was evaluated outside the porosity range of its data."""


def isotonic_increasing(y: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """Least-squares non-decreasing fit to ``y`` (pool-adjacent-violators).

    Parameters
    ----------
    y : array_like
        Values ordered by the independent variable.
    weights : array_like, optional
        Positive weights (default 1).

    Returns
    -------
    numpy.ndarray
        The isotonic regression of ``y`` (a new array).
    """
    yv = np.asarray(y, dtype=float)
    wv = np.ones_like(yv) if weights is None else np.asarray(weights, dtype=float)
    vals: list[float] = []
    wts: list[float] = []
    cnt: list[int] = []
    for yi, wi in zip(yv, wv, strict=True):
        vals.append(float(yi))
        wts.append(float(wi))
        cnt.append(1)
        while len(vals) > 1 and vals[-2] > vals[-1]:
            w = wts[-2] + wts[-1]
            v = (vals[-2] * wts[-2] + vals[-1] * wts[-1]) / w
            c = cnt[-2] + cnt[-1]
            del vals[-1], wts[-1], cnt[-1]
            vals[-1], wts[-1], cnt[-1] = v, w, c
    return np.repeat(np.asarray(vals), cnt)


@dataclass(frozen=True)
class PermeabilityTable:
    """Monotone PCHIP look-up of conductivity against porosity.

    Build with :meth:`from_data`, :meth:`from_table` or :meth:`from_csv`; call with
    porosities to get conductivities.

    Attributes
    ----------
    porosity : numpy.ndarray
        Strictly increasing knot porosities [1] (read-only).
    K : numpy.ndarray
        Non-decreasing knot conductivities (read-only), units of the source table
        (flowup tables: m^2/(Pa s)).
    extrapolation : {"clamp", "carman_kozeny"}
        Policy outside ``[porosity[0], porosity[-1]]``.
    tail_exponent : float
        Exponent of the Carman-Kozeny tails [1] (used only with ``"carman_kozeny"``).
    units : str
        Units of ``K`` (informative).
    """

    porosity: np.ndarray
    K: np.ndarray
    extrapolation: Extrapolation = "clamp"
    tail_exponent: float = float("nan")
    units: str = "m^2/(Pa s)"
    _interp: PchipInterpolator | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        eta = np.array(self.porosity, dtype=float)
        k = np.array(self.K, dtype=float)
        if eta.ndim != 1 or eta.shape != k.shape or eta.size < 2:
            raise ValueError("porosity and K must be 1-D of equal length >= 2")
        if np.any(np.diff(eta) <= 0):
            raise ValueError("knot porosities must be strictly increasing")
        if np.any(k <= 0) or np.any(np.diff(k) < 0):
            raise ValueError("knot conductivities must be positive and non-decreasing")
        if self.extrapolation not in EXTRAPOLATIONS:
            raise ValueError(
                f"extrapolation must be one of {EXTRAPOLATIONS}, got {self.extrapolation!r}"
            )
        if self.extrapolation == "carman_kozeny" and not np.isfinite(self.tail_exponent):
            raise ValueError("carman_kozeny extrapolation needs a finite tail_exponent")
        eta.setflags(write=False)
        k.setflags(write=False)
        object.__setattr__(self, "porosity", eta)
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "_interp", PchipInterpolator(eta, np.log(k), extrapolate=False))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_data(
        cls,
        porosity: ArrayLike,
        K: ArrayLike,
        extrapolation: Extrapolation = "clamp",
        monotone: Literal["isotonic", "strict"] = "isotonic",
        tail_exponent: float | None = None,
        units: str = "m^2/(Pa s)",
    ) -> PermeabilityTable:
        """Look-up from scattered points.

        Parameters
        ----------
        porosity : array_like
            Porosities [1], any order, duplicates allowed.
        K : array_like
            Conductivities (n,), (n, 3) or (n, 3, 3) (mean diagonal is used).
        extrapolation : {"clamp", "carman_kozeny"}
            Policy outside the data range.
        monotone : {"isotonic", "strict"}
            How non-monotone data are handled: isotonic regression of ``ln K`` or
            ``ValueError``.
        tail_exponent : float, optional
            Exponent of the power-law tails; default: raw Carman-Kozeny fit of the points.
        units : str
            Units of ``K``.
        """
        eta = np.asarray(porosity, dtype=float).ravel()
        k = mean_diagonal(K)
        if eta.shape != k.shape:
            raise ValueError(f"porosity {eta.shape} and K {k.shape} differ in length")
        good = np.isfinite(eta) & np.isfinite(k) & (eta > 0) & (k > 0)
        eta, k = eta[good], k[good]
        if np.unique(eta).size < 2:
            raise ValueError("a look-up table needs at least 2 distinct porosities")
        if tail_exponent is None:
            tail_exponent = fit_power_law(eta, k).exponent
        order = np.argsort(eta, kind="stable")
        eta, lk = eta[order], np.log(k[order])
        knots, inv, counts = np.unique(eta, return_inverse=True, return_counts=True)
        lk_mean = np.bincount(inv, weights=lk) / counts
        if np.any(np.diff(lk_mean) < 0):
            if monotone == "strict":
                raise ValueError(
                    "conductivity is not non-decreasing in porosity; use monotone='isotonic'"
                )
            if monotone != "isotonic":
                raise ValueError(f"monotone must be 'isotonic' or 'strict', got {monotone!r}")
            lk_mean = isotonic_increasing(lk_mean, counts)
        return cls(knots, np.exp(lk_mean), extrapolation, float(tail_exponent), units)

    @classmethod
    def from_table(
        cls,
        table: pd.DataFrame,
        branch: str | None = None,
        component: str = "mean",
        extrapolation: Extrapolation = "clamp",
        monotone: Literal["isotonic", "strict"] = "isotonic",
        tail_exponent: float | None = None,
        units: str = "m^2/(Pa s)",
    ) -> PermeabilityTable:
        """Look-up from a fit-stage table (columns ``porosity``, ``K11``, ``K22``, ``K33``).

        Parameters
        ----------
        table : pandas.DataFrame
            Fit-stage table (see :func:`flowup.fit.io.build_table`); not modified.
        branch : str, optional
            Restrict to ``"L"`` or ``"U"``; default all rows.
        component : {"mean", "K11", "K22", "K33"}
            Which conductivity to tabulate.
        extrapolation, monotone, tail_exponent, units
            As in :meth:`from_data`.
        """
        solved = solved_components(table)
        mask = usable_rows(table, solved)
        if branch is not None:
            if "branch" not in table.columns:
                raise KeyError("table has no 'branch' column to select a branch from")
            mask &= branch_labels(table["branch"]) == branch
        data = table[mask]
        if component == "mean":  # of the solved entries (CKFitSet.mean_of)
            k = data[list(solved)].to_numpy(dtype=float).mean(axis=1)
        elif component in solved:
            k = data[component].to_numpy(dtype=float)
        else:
            raise ValueError(f"component must be 'mean' or one of the solved {solved}, "
                             f"got {component!r}")
        return cls.from_data(
            data["porosity"].to_numpy(dtype=float), k, extrapolation, monotone, tail_exponent,
            units,
        )

    @classmethod
    def from_csv(cls, path: str | os.PathLike, **kwargs: object) -> PermeabilityTable:
        """Look-up from a table CSV (fit-stage or paper format, see
        :func:`flowup.fit.io.read_table`); keyword arguments as in :meth:`from_table`."""
        from flowup.fit.io import read_table

        return cls.from_table(read_table(path), **kwargs)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ evaluation
    @property
    def porosity_range(self) -> tuple[float, float]:
        """``(eta_min, eta_max)`` of the knots."""
        return float(self.porosity[0]), float(self.porosity[-1])

    def __call__(self, porosity: ArrayLike) -> np.ndarray:
        """Conductivity at ``porosity`` [1] (same shape), units of :attr:`K`.

        Warns
        -----
        PermeabilityExtrapolationWarning
            If any porosity lies outside the knot range.
        """
        eta = np.asarray(porosity, dtype=float)
        if np.any(~(eta > 0)):
            raise ValueError("porosity must be positive (and not NaN) for a K(eta) look-up")
        lo, hi = self.porosity_range
        below = eta < lo
        above = eta > hi
        inside = np.clip(eta, lo, hi)
        assert self._interp is not None
        lk = self._interp(inside)
        if below.any() or above.any():
            n_out = int(below.sum() + above.sum())
            warnings.warn(
                f"porosity outside look-up range [{lo:.6g}, {hi:.6g}] "
                f"({n_out} of {eta.size} values, extremes {float(eta.min()):.6g}.."
                f"{float(eta.max()):.6g}); extrapolation={self.extrapolation}",
                PermeabilityExtrapolationWarning,
                stacklevel=2,
            )
            if self.extrapolation == "carman_kozeny":
                lk = np.where(below, np.log(self.K[0]) + self.tail_exponent * np.log(
                    np.where(below, eta, lo) / lo), lk)
                lk = np.where(above, np.log(self.K[-1]) + self.tail_exponent * np.log(
                    np.where(above, eta, hi) / hi), lk)
        return np.exp(lk)
