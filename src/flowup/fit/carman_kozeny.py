"""Carman-Kozeny (power-law) fits of conductivity against porosity (paper §5.4.3, Table 2).

Two forms are fitted, both by least squares in log-log space:

* raw: ``K = C1 * eta**alpha1``  (two parameters, ``ln K = ln C1 + alpha1 ln eta``);
* normalized: ``K = C2 * (eta/eta0)**alpha2`` with ``eta0`` the porosity of the reference
  snapshot (100 kPa on loading; for a derived case such as D.r the parent's).

An unconstrained two-parameter fit of the normalized form is only a re-parametrisation of
the raw fit (``alpha2 == alpha1``, ``C2 == C1 eta0**alpha1``), yet the paper's Table 2 has
``alpha2 != alpha1``.  The paper's ``C2`` equals, to the printed digits, the measured mean
diagonal conductivity ``K0`` of the reference snapshot, and its ``alpha2`` is reproduced
(within 0.015) by a one-parameter fit through that point, ``ln(K/K0) = alpha2 ln(eta/eta0)``.
When ``K0`` is known the normalized fit is therefore *anchored* (``C2 = K0`` fixed); without
``K0`` it falls back to the re-parametrised free fit (``anchored=False``).

All functions are pure: they take arrays (porosity [1], conductivity in any fixed unit, SI
m^2/(Pa s) in flowup) and return frozen dataclasses; inputs are never modified.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats

COMPONENTS = ("K11", "K22", "K33")


@dataclass(frozen=True)
class PowerLawFit:
    """``K = prefactor * (eta / eta_scale) ** exponent`` fitted in log-log space.

    Attributes
    ----------
    prefactor : float
        ``C1`` (raw, ``eta_scale = 1``) or ``C2`` (normalized), in the units of ``K``.
    exponent : float
        ``alpha1`` or ``alpha2`` [1].
    eta_scale : float
        1 for the raw form, ``eta0`` for the normalized form [1].
    log_prefactor_se : float
        Standard error of ``ln(prefactor)``; 0 for an anchored fit (prefactor fixed).
    exponent_se : float
        Standard error of the exponent.
    prefactor_ci, exponent_ci : tuple of float
        Two-sided confidence intervals (level ``confidence``) from the t distribution with
        ``dof`` degrees of freedom; the prefactor interval is ``exp`` of the interval of
        ``ln(prefactor)`` (hence not symmetric).
    r2 : float
        Coefficient of determination of ``ln K`` (centred total sum of squares, also for the
        anchored fit, so it is comparable with the raw fit's).
    rmse_log : float
        Residual standard deviation of ``ln K`` (``sqrt(SS_res / dof)``).
    n : int
        Number of data points used.
    dof : int
        Residual degrees of freedom (``n - 2`` free; for an anchored fit points at the
        anchor itself carry no information and are not counted).
    anchored : bool
        True when the prefactor was fixed to a measured reference value.
    confidence : float
        Confidence level of the intervals.
    log_porosity_mean : float
        Mean of ``ln(eta / eta_scale)`` over the data (the band of the mean is narrowest
        there); 0-centred for an anchored fit.
    """

    prefactor: float
    exponent: float
    eta_scale: float
    log_prefactor_se: float
    exponent_se: float
    prefactor_ci: tuple[float, float]
    exponent_ci: tuple[float, float]
    r2: float
    rmse_log: float
    n: int
    dof: int
    anchored: bool = False
    confidence: float = 0.95
    log_porosity_mean: float = float("nan")

    @property
    def prefactor_se(self) -> float:
        """Standard error of the prefactor (delta method: ``prefactor * se(ln prefactor)``)."""
        return self.prefactor * self.log_prefactor_se

    def __call__(self, porosity: ArrayLike) -> np.ndarray:
        """Evaluate the fitted law at ``porosity`` [1]; returns ``K`` in the fit's units."""
        eta = np.asarray(porosity, dtype=float)
        return self.prefactor * (eta / self.eta_scale) ** self.exponent

    def mean_band(self, porosity: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The law and the two-sided confidence band of its mean (level ``confidence``).

        Parameters
        ----------
        porosity : array_like
            Porosities [1] where the band is evaluated.

        Returns
        -------
        (fit, lower, upper) : arrays of ``porosity``'s shape, units of ``K`` (NaN without
        residual degrees of freedom). An anchored fit's band has zero width at
        ``eta_scale``.
        """
        g = np.log(np.asarray(porosity, dtype=float) / self.eta_scale)
        centre = np.log(self.prefactor) + self.exponent * g
        if self.anchored:
            se = np.abs(g) * self.exponent_se
        else:
            se = np.sqrt(self.rmse_log**2 / self.n
                         + (g - self.log_porosity_mean) ** 2 * self.exponent_se**2)
        tq = _t_quantile(self.confidence, self.dof)
        return np.exp(centre), np.exp(centre - tq * se), np.exp(centre + tq * se)

    def to_dict(self) -> dict[str, Any]:
        """Plain-python dictionary (JSON-serialisable)."""
        out = asdict(self)
        out["prefactor_ci"] = list(self.prefactor_ci)
        out["exponent_ci"] = list(self.exponent_ci)
        out["prefactor_se"] = self.prefactor_se
        return out


@dataclass(frozen=True)
class CKFit:
    """Raw and normalized Carman-Kozeny fits of one conductivity series.

    Attributes
    ----------
    raw : PowerLawFit
        ``K = C1 eta^alpha1``.
    normalized : PowerLawFit or None
        ``K = C2 (eta/eta0)^alpha2``; None when no ``eta0`` was given.
    eta0 : float or None
        Reference porosity [1].
    K0 : float or None
        Measured reference conductivity used to anchor the normalized fit (units of ``K``).
    """

    raw: PowerLawFit
    normalized: PowerLawFit | None
    eta0: float | None
    K0: float | None

    @property
    def C1(self) -> float:
        return self.raw.prefactor

    @property
    def alpha1(self) -> float:
        return self.raw.exponent

    @property
    def C2(self) -> float:
        return float("nan") if self.normalized is None else self.normalized.prefactor

    @property
    def alpha2(self) -> float:
        return float("nan") if self.normalized is None else self.normalized.exponent

    def to_dict(self) -> dict[str, Any]:
        """Flat summary plus the full raw/normalized records (JSON-serialisable)."""
        return {
            "C1": self.C1,
            "alpha1": self.alpha1,
            "C2": _nan_to_none(self.C2),
            "alpha2": _nan_to_none(self.alpha2),
            "eta0": self.eta0,
            "K0": self.K0,
            "raw": self.raw.to_dict(),
            "normalized": None if self.normalized is None else self.normalized.to_dict(),
        }


@dataclass(frozen=True)
class ReferenceState:
    """Reference snapshot of the normalized fit.

    Attributes
    ----------
    porosity : float
        ``eta0`` [1].
    K_diag : tuple of float
        ``(K11, K22, K33)`` of the reference snapshot (units of the table's ``K``; NaN for
        an axis that was not solved).
    """

    porosity: float
    K_diag: tuple[float, float, float]

    @property
    def K_mean(self) -> float:
        """Mean of the solved diagonal entries, the anchor ``K0`` of the mean fit."""
        k = np.asarray(self.K_diag, dtype=float)
        return float(k[np.isfinite(k)].mean()) if np.isfinite(k).any() else float("nan")


@dataclass(frozen=True)
class CKFitSet:
    """Fits of one table: mean diagonal, each diagonal component, each branch.

    Attributes
    ----------
    mean : CKFit
        Fit of ``(K11 + K22 + K33) / 3`` over all usable rows (the paper's Table 2); of
        the mean of the solved entries when the table has only some axes (``mean_of``).
    components : Mapping[str, CKFit]
        ``"K11"``, ``"K22"``, ``"K33"`` fitted separately (the solved ones).
    branches : Mapping[str, CKFit]
        Mean-diagonal fit restricted to each branch present (``"L"``, ``"U"``).
    reference : ReferenceState or None
        The reference state used for the normalized fits.
    n_rows : int
        Rows used (converged, finite, positive).
    n_excluded : int
        Rows dropped (not converged, missing or non-positive values).
    mean_of : tuple of str
        The diagonal entries the mean fit averages: all of :data:`COMPONENTS`, or the
        solved ones of a case with ``flow.axes`` a subset (``("K11",)`` for ``[x]``).
    """

    mean: CKFit
    components: Mapping[str, CKFit] = field(default_factory=dict)
    branches: Mapping[str, CKFit] = field(default_factory=dict)
    reference: ReferenceState | None = None
    n_rows: int = 0
    n_excluded: int = 0
    mean_of: tuple[str, ...] = COMPONENTS

    def __post_init__(self) -> None:
        object.__setattr__(self, "components", MappingProxyType(dict(self.components)))
        object.__setattr__(self, "branches", MappingProxyType(dict(self.branches)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary: flat Table-2 numbers plus all fits."""
        out = {
            k: v for k, v in self.mean.to_dict().items() if k not in ("raw", "normalized")
        }
        out.update(
            {
                "n_rows": self.n_rows,
                "n_excluded": self.n_excluded,
                "mean_of": list(self.mean_of),
                "mean": self.mean.to_dict(),
                "components": {k: v.to_dict() for k, v in self.components.items()},
                "branches": {k: v.to_dict() for k, v in self.branches.items()},
                "reference": None
                if self.reference is None
                else {"porosity": self.reference.porosity, "K_diag": list(self.reference.K_diag)},
            }
        )
        return out


def _nan_to_none(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def mean_diagonal(K: ArrayLike) -> np.ndarray:
    """Mean of the diagonal of conductivities given as (n,), (n, 3) diagonal or (n, 3, 3).

    Parameters
    ----------
    K : array_like
        Scalar conductivities (n,), diagonals (n, 3) or full tensors (n, 3, 3).

    Returns
    -------
    numpy.ndarray
        Shape (n,), same units as ``K``.
    """
    arr = np.asarray(K, dtype=float)
    if arr.ndim == 1:
        return arr.copy()
    if arr.ndim == 2 and arr.shape[1] == 3:
        return arr.mean(axis=1)
    if arr.ndim == 3 and arr.shape[1:] == (3, 3):
        return np.einsum("nii->n", arr) / 3.0
    raise ValueError(f"K must have shape (n,), (n, 3) or (n, 3, 3); got {arr.shape}")


def _t_quantile(confidence: float, dof: int) -> float:
    if dof <= 0:
        return float("nan")
    return float(stats.t.ppf(0.5 + confidence / 2.0, dof))


def fit_power_law(
    porosity: ArrayLike,
    K: ArrayLike,
    eta_scale: float = 1.0,
    anchor: float | None = None,
    confidence: float = 0.95,
) -> PowerLawFit:
    """Least-squares fit of ``ln K = ln C + a ln(eta / eta_scale)``.

    Parameters
    ----------
    porosity : array_like
        Porosities [1], shape (n,), all in (0, 1].
    K : array_like
        Positive conductivities (n,), any fixed unit (flowup: m^2/(Pa s)).
    eta_scale : float
        Porosity normalisation [1] (1 for the raw law, ``eta0`` for the normalized law).
    anchor : float, optional
        If given, the prefactor is fixed to this value (units of ``K``) and only the
        exponent is fitted (regression through the origin of ``ln(K/anchor)`` on
        ``ln(eta/eta_scale)``).
    confidence : float
        Level of the two-sided confidence intervals (t distribution).

    Returns
    -------
    PowerLawFit
    """
    eta = np.asarray(porosity, dtype=float).ravel()
    k = np.asarray(K, dtype=float).ravel()
    if eta.shape != k.shape:
        raise ValueError(f"porosity {eta.shape} and K {k.shape} differ in length")
    if not (0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if np.any(~np.isfinite(eta)) or np.any(~np.isfinite(k)):
        raise ValueError("porosity and K must be finite (drop missing rows first)")
    if np.any(eta <= 0) or np.any(k <= 0):
        raise ValueError("porosity and K must be positive for a log-log fit")
    if not (eta_scale > 0):
        raise ValueError(f"eta_scale must be positive, got {eta_scale}")
    x = np.log(eta / eta_scale)
    y = np.log(k)
    n = x.size
    ss_tot = float(np.sum((y - y.mean()) ** 2)) if n else float("nan")
    if anchor is None:
        if n < 2 or np.ptp(x) == 0:
            raise ValueError(f"need at least 2 distinct porosities for a fit, got n={n}")
        xm, ym = x.mean(), y.mean()
        sxx = float(np.sum((x - xm) ** 2))
        a = float(np.sum((x - xm) * (y - ym)) / sxx)
        b = float(ym - a * xm)
        res = y - (b + a * x)
        dof = n - 2
        ss_res = float(res @ res)
        s2 = ss_res / dof if dof > 0 else float("nan")
        se_a = float(np.sqrt(s2 / sxx))
        se_b = float(np.sqrt(s2 * (1.0 / n + xm**2 / sxx)))
        ln_c = b
    else:
        if not (anchor > 0):
            raise ValueError(f"anchor must be a positive conductivity, got {anchor}")
        ln_c = float(np.log(anchor))
        yy = y - ln_c
        # points at the anchor (x = 0) carry no information about the slope
        informative = np.abs(x) > 1e-14
        sxx = float(x @ x)
        if informative.sum() < 1 or sxx == 0:
            raise ValueError("anchored fit needs a point with porosity != eta_scale")
        a = float((x @ yy) / sxx)
        res = yy - a * x
        dof = int(informative.sum()) - 1
        ss_res = float(res @ res)
        s2 = ss_res / dof if dof > 0 else float("nan")
        se_a = float(np.sqrt(s2 / sxx))
        se_b = 0.0
    tq = _t_quantile(confidence, dof)
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    return PowerLawFit(
        prefactor=float(np.exp(ln_c)),
        exponent=a,
        eta_scale=float(eta_scale),
        log_prefactor_se=se_b,
        exponent_se=se_a,
        prefactor_ci=(float(np.exp(ln_c - tq * se_b)), float(np.exp(ln_c + tq * se_b))),
        exponent_ci=(a - tq * se_a, a + tq * se_a),
        r2=float(r2),
        rmse_log=float(np.sqrt(s2)),
        n=int(n),
        dof=int(dof),
        anchored=anchor is not None,
        confidence=float(confidence),
        log_porosity_mean=0.0 if anchor is not None else float(x.mean()),
    )


def fit_carman_kozeny(
    porosity: ArrayLike,
    K: ArrayLike,
    eta0: float | None = None,
    K0: float | None = None,
    confidence: float = 0.95,
) -> CKFit:
    """Raw and normalized Carman-Kozeny fits (paper Table 2).

    Parameters
    ----------
    porosity : array_like
        Porosity of each snapshot [1], shape (n,).
    K : array_like
        Conductivity of each snapshot: (n,), diagonals (n, 3) or tensors (n, 3, 3); the
        mean of the diagonal is fitted. Units arbitrary but fixed (flowup: m^2/(Pa s)).
    eta0 : float, optional
        Reference porosity of the normalized law [1] (100 kPa on loading; for a derived
        case the parent's). Without it only the raw fit is made.
    K0 : float, optional
        Measured mean-diagonal conductivity at the reference snapshot (units of ``K``).
        When given, the normalized fit is anchored (``C2 = K0``), which reproduces the
        paper's Table 2; otherwise ``C2 = C1 eta0^alpha1``, ``alpha2 = alpha1``.
    confidence : float
        Confidence level of the intervals.

    Returns
    -------
    CKFit

    Examples
    --------
    Conductivities that follow ``K = 2e-6 eta^5.5`` exactly give back the law, and the
    normalized fit at eta0 = 0.35 the same exponent with ``C2 = C1 eta0^alpha1``:

    >>> import numpy as np
    >>> eta = np.array([0.33, 0.35, 0.37, 0.39])
    >>> fit = fit_carman_kozeny(eta, 2e-6 * eta**5.5, eta0=0.35)
    >>> round(fit.alpha1, 6), round(fit.C1 / 2e-6, 6), round(fit.alpha2, 6)
    (5.5, 1.0, 5.5)
    >>> round(fit.C2 / (2e-6 * 0.35**5.5), 6), fit.raw.r2
    (1.0, 1.0)
    """
    k = mean_diagonal(K)
    eta = np.asarray(porosity, dtype=float).ravel()
    raw = fit_power_law(eta, k, 1.0, None, confidence)
    normalized = None
    if eta0 is not None:
        if not (0 < eta0 <= 1):
            raise ValueError(f"eta0 must be a porosity in (0, 1], got {eta0}")
        normalized = fit_power_law(eta, k, float(eta0), K0, confidence)
    return CKFit(
        raw=raw,
        normalized=normalized,
        eta0=None if eta0 is None else float(eta0),
        K0=None if K0 is None else float(K0),
    )


def solved_components(table: pd.DataFrame) -> tuple[str, ...]:
    """The diagonal entries a table has values for (``flow.axes`` of its case).

    >>> solved_components(pd.DataFrame({"K11": [1.0], "K22": [np.nan], "K33": [np.nan]}))
    ('K11',)
    """
    missing = [c for c in COMPONENTS if c not in table.columns]
    if missing:
        raise KeyError(f"table lacks column(s) {missing} (has: {list(table.columns)})")
    vals = table[list(COMPONENTS)].apply(pd.to_numeric, errors="coerce")
    return tuple(c for c in COMPONENTS if np.isfinite(vals[c].to_numpy(dtype=float)).any())


def usable_rows(table: pd.DataFrame, components: tuple[str, ...] = COMPONENTS) -> pd.Series:
    """Boolean mask of rows usable for a fit: converged, finite, positive porosity/K.

    ``table`` needs ``porosity``, ``K11``, ``K22``, ``K33``; only ``components`` of them
    must be finite (:func:`solved_components` for a case solved along some axes). An
    optional ``converged`` column (bool) excludes failed solves.
    """
    missing = [c for c in ("porosity", *COMPONENTS) if c not in table.columns]
    if missing:
        raise KeyError(f"table lacks column(s) {missing} (has: {list(table.columns)})")
    vals = table[["porosity", *components]].apply(pd.to_numeric, errors="coerce")
    ok = np.isfinite(vals.to_numpy(dtype=float)).all(axis=1) & (vals.to_numpy() > 0).all(axis=1)
    mask = pd.Series(ok, index=table.index)
    if "converged" in table.columns:
        conv = table["converged"].map(_truthy)
        mask &= conv
    return mask


def branch_labels(column: pd.Series) -> np.ndarray:
    """Branch labels as a str array, ``""`` where missing (NaN/None)."""
    return np.asarray(["" if pd.isna(v) else str(v) for v in column], dtype=object)


def _truthy(v: Any) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("1", "true", "yes", "y", "t")
    try:
        return bool(v) and not (isinstance(v, float) and np.isnan(v))
    except (TypeError, ValueError):
        return False


def _too_few_rows(table: pd.DataFrame, n_usable: int, components: tuple[str, ...]) -> str:
    """Why a table leaves fewer than 2 rows to fit, naming its case and the axes it has."""
    cases = sorted({str(c) for c in table["case"].dropna()}) if "case" in table else []
    where = f"case {', '.join(cases)}: " if cases else ""
    if not components:
        return f"{where}no axis was solved (K11, K22 and K33 are all missing)"
    return (f"{where}need at least 2 usable rows for a fit, got {n_usable} of {len(table)} "
            f"(rows must be converged with finite, positive porosity and "
            f"{', '.join(components)})")


def reference_state(
    table: pd.DataFrame, load_kpa: float = 100.0, branch: str = "L"
) -> ReferenceState | None:
    """Reference snapshot (load ``load_kpa`` on ``branch``) of a fit table, or None.

    Parameters
    ----------
    table : pandas.DataFrame
        Needs ``load_kpa``, ``branch``, ``porosity``, ``K11``, ``K22``, ``K33``; rows with a
        ``removal_set`` other than 0 are not considered.
    load_kpa : float
        Load of the reference snapshot [kPa].
    branch : str
        ``"L"`` (loading) or ``"U"`` (unloading).

    Returns
    -------
    ReferenceState or None
        None when the table has no such usable row.
    """
    if "load_kpa" not in table.columns or "branch" not in table.columns:
        return None
    sel = usable_rows(table, solved_components(table))
    sel &= np.isclose(pd.to_numeric(table["load_kpa"], errors="coerce"), load_kpa)
    sel &= branch_labels(table["branch"]) == branch
    if "removal_set" in table.columns:
        sel &= pd.to_numeric(table["removal_set"], errors="coerce").fillna(0) == 0
    rows = table[sel]
    if rows.empty:
        return None
    row = rows.iloc[0]
    return ReferenceState(
        porosity=float(row["porosity"]),
        K_diag=tuple(float(pd.to_numeric(row[c], errors="coerce"))  # type: ignore[arg-type]
                     for c in COMPONENTS),
    )


def fit_table(
    table: pd.DataFrame,
    reference: ReferenceState | None = None,
    eta0: float | None = None,
    K0: float | None = None,
    confidence: float = 0.95,
) -> CKFitSet:
    """All Carman-Kozeny fits of one table (mean, per component, per branch).

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``porosity``, ``K11``, ``K22``, ``K33`` (one unit for all), optional
        ``branch``, ``converged``, ``load_kpa``, ``removal_set``. Not modified.
    reference : ReferenceState, optional
        Reference snapshot for the normalized fits (``eta0`` and the anchors ``K0`` of the
        mean and of each component); by default :func:`reference_state` of the table
        itself (100 kPa, loading). For a derived case (D.r) pass the parent's.
    eta0 : float, optional
        Override of the reference porosity. If it differs from ``reference.porosity`` the
        reference is dropped (no measured conductivity is known at that porosity).
    K0 : float, optional
        Override of the anchor of the mean-diagonal (and per-branch) normalized fits, in
        the units of the table; needs ``eta0`` or a reference. Component fits are anchored
        only by a reference.
    confidence : float
        Confidence level of the intervals.

    Returns
    -------
    CKFitSet
    """
    if reference is None:
        reference = reference_state(table)
    if (
        eta0 is not None
        and reference is not None
        and not np.isclose(eta0, reference.porosity, rtol=0, atol=1e-12)
    ):
        reference = None
    e0 = eta0 if eta0 is not None else (None if reference is None else reference.porosity)
    if K0 is not None and e0 is None:
        raise ValueError("K0 given without eta0 (and the table has no reference snapshot)")
    solved = solved_components(table)
    mask = usable_rows(table, solved)
    data = table[mask]
    if not solved or len(data) < 2:
        raise ValueError(_too_few_rows(table, len(data), solved))
    eta = data["porosity"].to_numpy(dtype=float)
    ksolved = data[list(solved)].to_numpy(dtype=float)
    # the mean of the solved diagonal entries: (K11 + K22 + K33) / 3 when all were solved
    kmean = ksolved.mean(axis=1)
    k0 = K0
    if k0 is None and reference is not None:
        # the reference's mean over the same entries (a parent may have solved more axes)
        ref = np.array([reference.K_diag[COMPONENTS.index(c)] for c in solved], dtype=float)
        k0 = float(ref.mean()) if np.isfinite(ref).all() else None
    mean = fit_carman_kozeny(eta, kmean, e0, k0, confidence)
    components = {}
    for i, name in enumerate(solved):
        k0i = None if reference is None else reference.K_diag[COMPONENTS.index(name)]
        if k0i is not None and not np.isfinite(k0i):
            k0i = None
        components[name] = fit_carman_kozeny(eta, ksolved[:, i], e0, k0i, confidence)
    branches = {}
    if "branch" in data.columns:
        labels = branch_labels(data["branch"])
        for br in sorted(set(labels) - {""}):
            sel = labels == br
            if sel.sum() >= 3:
                branches[br] = fit_carman_kozeny(eta[sel], kmean[sel], e0, k0, confidence)
    return CKFitSet(
        mean=mean,
        components=components,
        branches=branches,
        reference=reference,
        n_rows=int(mask.sum()),
        n_excluded=int((~mask).sum()),
        mean_of=solved,
    )
