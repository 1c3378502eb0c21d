"""Readers for what the report shows: fit tables, Carman-Kozeny fits, Biot studies, solves.

Every reader is tolerant: optional fields may be absent, alternative key names used by
the stages are accepted, and the column/key names live in the constants below so a stage
changing its output is adapted in one place.  Conductivities are returned both in SI
(``K11``..., m^2/(Pa s)) and in the paper's units (``K11_paper``..., Pa^-1 s^-1 cm^2, see
:func:`to_paper`).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flowup.io import ArtifactError, read_artifact

# --- column names of the fit table (results/{case}/fit/table.csv) -------------------------
#: Diagonal conductivities in SI, m^2/(Pa s).
K_DIAG = ("K11", "K22", "K33")
#: Off-diagonal conductivities (optional).
K_OFFDIAG = ("K12", "K13", "K21", "K23", "K31", "K32")
#: Column aliases -> canonical name (the paper's CSVs and older stage outputs).
TABLE_ALIASES = {"load_kPa": "load_kpa", "load": "load_kpa", "phase": "branch"}
#: Columns already in the paper's units that a table may carry instead of SI values.
K_PAPER_SOURCES = {k: (f"{k}_paper", f"{k}_paper_units") for k in K_DIAG}
#: Suffix of the paper-unit columns the report adds (``K11_paper``...).
PAPER_SUFFIX = "_paper"
#: Column with the mean of the diagonal in the paper's units.
KMEAN_PAPER = "Kmean_paper"

# --- how SI conductivities are compared with the paper -----------------------------------
#: Edge of the paper's box (the length scale of its conductivities), m.
PAPER_BOX_LENGTH = 1.0e-2
#: ``"grain"``: physical K of the same grains (the paper's 1 cm box holds grains of the
#: radii flowup uses, so no geometric rescaling); ``"box"``: rescale the geometry so that
#: the case's box edge becomes 1 cm (only equivalent for the paper-size profile).
PAPER_SCALING = "grain"

_SI_UNITS = ("m^2/(Pa s)", "m2/(Pa s)", "m^2 Pa^-1 s^-1", "m^2/(Pa*s)")


def _to_paper_units_function():
    """``to_paper_units(K, box_length, viscosity)`` from the stage that owns it."""
    for modname in ("flowup.upscale", "flowup.fit.units", "flowup.fit"):
        try:
            mod = __import__(modname, fromlist=["to_paper_units"])
        except ImportError:
            continue
        fn = getattr(mod, "to_paper_units", None)
        if callable(fn):
            return fn
    return None


def to_paper(
    K_si: Any,
    viscosity: Any = 1.0,
    box_length: Any = None,
    scaling: str | None = None,
) -> np.ndarray:
    """SI conductivity (m^2/(Pa s)) -> the paper's Pa^-1 s^-1 cm^2 at mu = 1 Pa s.

    Parameters
    ----------
    K_si : array_like
        Conductivity, m^2/(Pa s), from a solve with viscosity ``viscosity``.
    viscosity : float or array_like
        Viscosity of the Stokes solves, Pa s (broadcast against ``K_si``).
    box_length : float or array_like, optional
        Edge of the case's box, m (only for ``scaling="box"``).
    scaling : {"grain", "box"}, optional
        Default :data:`PAPER_SCALING`.

    Notes
    -----
    The conversion itself is the fit stage's ``to_paper_units(K, box_length, viscosity)``
    (looked up in ``flowup.upscale`` and ``flowup.fit.units``); with ``"grain"`` it is
    called with the paper's box edge, i.e. ``K [cm^2/(Pa s)] = 1e4 K_SI * viscosity``.
    """
    mode = scaling or PAPER_SCALING
    if mode == "box":
        if box_length is None:
            raise ValueError("scaling='box' needs the box_length of the case (m)")
        length = np.asarray(box_length, dtype=float)
    elif mode == "grain":
        length = np.asarray(PAPER_BOX_LENGTH)
    else:
        raise ValueError(f"scaling must be 'grain' or 'box', got {mode!r}")
    fn = _to_paper_units_function()
    visc = np.asarray(viscosity, dtype=float)
    if fn is None:
        factor = (PAPER_BOX_LENGTH / length) ** 2 * visc * 1e4
    else:
        factor = np.vectorize(lambda b, m: float(fn(1.0, float(b), float(m))))(length, visc)
    return np.asarray(K_si, dtype=float) * factor


def _bool_series(values: pd.Series) -> pd.Series:
    def conv(v: Any) -> bool:
        if isinstance(v, str):
            return v.strip().lower() in ("true", "1", "yes", "y", "t")
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return False
        return bool(v)

    return values.map(conv).astype(bool)


def normalize_table(
    df: pd.DataFrame,
    viscosity: float = 1.0,
    box_length: float | None = None,
    scaling: str | None = None,
) -> pd.DataFrame:
    """Canonical report table from a fit table (returns a new frame).

    Adds ``removal_set`` (0), ``converged`` (True), ``branch`` ("L") when absent, the
    paper-unit columns ``K11_paper``... and ``Kmean_paper`` (mean of the diagonal).  SI
    columns win over paper-unit columns when both are present; a per-row ``box_length``
    or ``viscosity`` column overrides the arguments.
    """
    out = df.rename(columns={k: v for k, v in TABLE_ALIASES.items() if v not in df.columns})
    out = out.copy()
    if "load_kpa" not in out.columns:
        raise ValueError(f"table lacks load_kpa (has {list(df.columns)})")
    out["load_kpa"] = pd.to_numeric(out["load_kpa"], errors="coerce").astype(float)
    out["branch"] = out["branch"].astype(str) if "branch" in out.columns else "L"
    if "removal_set" in out.columns:
        out["removal_set"] = pd.to_numeric(out["removal_set"], errors="coerce").fillna(0)
        out["removal_set"] = out["removal_set"].astype(int)
    else:
        out["removal_set"] = 0
    out["converged"] = _bool_series(out["converged"]) if "converged" in out.columns else True
    if "porosity_rule_I" in out.columns:
        out["porosity_rule_I"] = pd.to_numeric(out["porosity_rule_I"],
                                               errors="coerce").astype(float)
    if "porosity" in out.columns:
        out["porosity"] = pd.to_numeric(out["porosity"], errors="coerce").astype(float)
    else:
        out["porosity"] = np.nan
    visc = out["viscosity"].to_numpy(float) if "viscosity" in out.columns else viscosity
    blen = out["box_length"].to_numpy(float) if "box_length" in out.columns else box_length
    for k in K_DIAG:
        paper = f"{k}{PAPER_SUFFIX}"
        if k in out.columns:
            out[k] = pd.to_numeric(out[k], errors="coerce").astype(float)
            out[paper] = to_paper(out[k].to_numpy(), visc, blen, scaling)
        else:
            src = next((c for c in K_PAPER_SOURCES[k] if c in out.columns), None)
            out[k] = np.nan
            out[paper] = pd.to_numeric(out[src], errors="coerce") if src else np.nan
    out[KMEAN_PAPER] = out[[f"{k}{PAPER_SUFFIX}" for k in K_DIAG]].mean(axis=1, skipna=False)
    return out


def read_case_table(
    path: str | os.PathLike,
    viscosity: float = 1.0,
    box_length: float | None = None,
    scaling: str | None = None,
) -> pd.DataFrame:
    """Read ``results/{case}/fit/table.csv`` into the canonical report table."""
    p = Path(path)
    try:
        df = pd.read_csv(p, dtype={"snap": str, "branch": str, "case": str})
    except FileNotFoundError:
        raise ArtifactError(f"{p}: table does not exist") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ArtifactError(f"{p}: cannot parse table: {exc}") from exc
    try:
        return normalize_table(df, viscosity, box_length, scaling)
    except ValueError as exc:
        raise ArtifactError(f"{p}: {exc}") from exc


# --- Carman-Kozeny fits (results/{case}/fit/ck_fit.json) ----------------------------------
_CK_KEYS = {
    "C1": ("C1", "C_1", "c1", "prefactor1"),
    "alpha1": ("alpha1", "alpha_1", "a1", "exponent1"),
    "C2": ("C2", "C_2", "c2", "prefactor2"),
    "alpha2": ("alpha2", "alpha_2", "a2", "exponent2"),
    "eta0": ("eta0", "eta_0", "porosity0"),
    "K0": ("K0", "K_0"),
}


def _first(d: Mapping[str, Any], keys: Iterable[str]) -> Any:
    for k in keys:
        if k in d and d[k] is not None:
            return d[k]
    return None


def _num(v: Any) -> float:
    try:
        out = float(v)
    except (TypeError, ValueError):
        return float("nan")
    return out


def _pair(v: Any) -> tuple[float, float] | None:
    if isinstance(v, (list, tuple)) and len(v) == 2:
        return (_num(v[0]), _num(v[1]))
    return None


@dataclass(frozen=True)
class PowerLaw:
    """One fitted law ``K = prefactor (eta/eta_scale)^exponent`` (prefactor in paper units).

    Attributes
    ----------
    prefactor : float
        Pa^-1 s^-1 cm^2 (converted like the table's K).
    exponent : float
        1.
    eta_scale : float
        1 (raw form) or ``eta0`` (normalized form).
    prefactor_ci, exponent_ci : tuple or None
        Confidence intervals (prefactor in Pa^-1 s^-1 cm^2).
    exponent_se, log_prefactor_se : float
        Standard errors (NaN when unknown).
    r2 : float
        Coefficient of determination (NaN when unknown).
    n, dof : int
        Points used and residual degrees of freedom (-1 when unknown).
    anchored : bool
        Prefactor fixed to a measured value.
    confidence : float
        Level of the intervals.
    """

    prefactor: float
    exponent: float
    eta_scale: float = 1.0
    prefactor_ci: tuple[float, float] | None = None
    exponent_ci: tuple[float, float] | None = None
    exponent_se: float = float("nan")
    log_prefactor_se: float = float("nan")
    r2: float = float("nan")
    n: int = -1
    dof: int = -1
    anchored: bool = False
    confidence: float = 0.95

    def __call__(self, eta: Any) -> np.ndarray:
        """K in Pa^-1 s^-1 cm^2 at porosity ``eta`` [1]."""
        return self.prefactor * (np.asarray(eta, dtype=float) / self.eta_scale) ** self.exponent


@dataclass(frozen=True)
class CKFitSummary:
    """A case's Carman-Kozeny fits as the report uses them.

    Attributes
    ----------
    raw : PowerLaw or None
        ``K = C1 eta^alpha1``.
    normalized : PowerLaw or None
        ``K = C2 (eta/eta0)^alpha2``.
    eta0 : float
        Reference porosity [1] (NaN if unknown).
    K0 : float
        Reference mean conductivity, Pa^-1 s^-1 cm^2 (NaN if unknown).
    n_rows, n_excluded : int
        Table rows used / dropped by the fit (-1 if unknown).
    raw_json : dict
        The file as read.
    """

    raw: PowerLaw | None
    normalized: PowerLaw | None
    eta0: float = float("nan")
    K0: float = float("nan")
    n_rows: int = -1
    n_excluded: int = -1
    raw_json: dict[str, Any] = field(default_factory=dict)

    @property
    def C1(self) -> float:
        return float("nan") if self.raw is None else self.raw.prefactor

    @property
    def alpha1(self) -> float:
        return float("nan") if self.raw is None else self.raw.exponent

    @property
    def C2(self) -> float:
        return float("nan") if self.normalized is None else self.normalized.prefactor

    @property
    def alpha2(self) -> float:
        return float("nan") if self.normalized is None else self.normalized.exponent


def _law(
    record: Mapping[str, Any] | None,
    prefactor: float,
    exponent: float,
    eta_scale: float,
    factor: float,
) -> PowerLaw | None:
    rec = dict(record or {})
    pre = _num(_first(rec, ("prefactor", "C"))) if rec else prefactor
    exp_ = _num(_first(rec, ("exponent", "alpha"))) if rec else exponent
    if not math.isfinite(pre):
        pre = prefactor
    if not math.isfinite(exp_):
        exp_ = exponent
    if not (math.isfinite(pre) and math.isfinite(exp_)):
        return None
    scale = _num(rec.get("eta_scale", eta_scale))
    pci = _pair(_first(rec, ("prefactor_ci", "C_ci", "ci_prefactor")))
    return PowerLaw(
        prefactor=pre * factor,
        exponent=exp_,
        eta_scale=scale if math.isfinite(scale) and scale > 0 else 1.0,
        prefactor_ci=None if pci is None else (pci[0] * factor, pci[1] * factor),
        exponent_ci=_pair(_first(rec, ("exponent_ci", "alpha_ci", "ci_exponent"))),
        exponent_se=_num(_first(rec, ("exponent_se", "alpha_se", "se_exponent"))),
        log_prefactor_se=_num(_first(rec, ("log_prefactor_se", "se_log_prefactor"))),
        r2=_num(_first(rec, ("r2", "R2", "r_squared"))),
        n=int(_num(rec.get("n", -1))) if math.isfinite(_num(rec.get("n", -1))) else -1,
        dof=int(_num(rec.get("dof", -1))) if math.isfinite(_num(rec.get("dof", -1))) else -1,
        anchored=bool(rec.get("anchored", False)),
        confidence=_num(rec.get("confidence", 0.95)),
    )


def read_ck_fit(
    path: str | os.PathLike, viscosity: float = 1.0, box_length: float | None = None
) -> CKFitSummary:
    """Read ``ck_fit.json`` (flat Table-2 keys and/or ``mean.raw``/``mean.normalized``).

    Prefactors in SI (``units`` ``m^2/(Pa s)``, the fit stage's default) are converted with
    :func:`to_paper` like the table; without a ``units`` key they are taken as SI too.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{p}: fit does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtifactError(f"{p}: not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ArtifactError(f"{p}: expected a JSON object")
    units = str(data.get("units", "m^2/(Pa s)"))
    paper_units = ("cm" in units) or units.lower() == "paper"
    factor = 1.0 if paper_units else float(to_paper(1.0, viscosity, box_length))
    flat = {k: _num(_first(data, keys)) for k, keys in _CK_KEYS.items()}
    mean = data.get("mean") if isinstance(data.get("mean"), dict) else {}
    raw_rec = mean.get("raw") if isinstance(mean.get("raw"), dict) else data.get("raw")
    norm_rec = mean.get("normalized") if isinstance(mean.get("normalized"), dict) else None
    if norm_rec is None and isinstance(data.get("normalized"), dict):
        norm_rec = data["normalized"]
    eta0 = flat["eta0"]
    raw = _law(raw_rec if isinstance(raw_rec, dict) else None, flat["C1"], flat["alpha1"], 1.0,
               factor)
    norm = _law(norm_rec, flat["C2"], flat["alpha2"], eta0 if math.isfinite(eta0) else 1.0,
                factor)
    if norm is not None and not math.isfinite(eta0):
        eta0 = norm.eta_scale
    return CKFitSummary(
        raw=raw,
        normalized=norm,
        eta0=eta0,
        K0=flat["K0"] * factor if math.isfinite(flat["K0"]) else float("nan"),
        n_rows=int(_num(data.get("n_rows", -1))) if data.get("n_rows") is not None else -1,
        n_excluded=int(_num(data.get("n_excluded", -1)))
        if data.get("n_excluded") is not None
        else -1,
        raw_json=data,
    )


def loglog_band(
    eta: Any, K: Any, grid: Any, confidence: float = 0.95, anchor: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares fit of ``ln K`` on ``ln eta`` and the confidence band of its mean
    (:func:`flowup.fit.carman_kozeny.fit_power_law` and its ``mean_band``).

    Parameters
    ----------
    eta, K : array_like
        Data: porosity [1] and positive conductivity (any fixed unit); non-finite or
        non-positive pairs are dropped.
    grid : array_like
        Porosities [1] where the band is evaluated.
    confidence : float
        Level of the two-sided band (t distribution).
    anchor : (eta0, K0), optional
        Fit through this point (one parameter, the exponent), as the paper's normalized fit.

    Returns
    -------
    (fit, lower, upper) : arrays of ``grid``'s shape, units of ``K``; NaN when the data
    leave no residual degree of freedom.
    """
    from flowup.fit.carman_kozeny import fit_power_law

    e = np.asarray(eta, dtype=float).ravel()
    k = np.asarray(K, dtype=float).ravel()
    ok = np.isfinite(e) & np.isfinite(k) & (e > 0) & (k > 0)
    nan = np.full(np.shape(grid), np.nan)
    try:
        fit = fit_power_law(e[ok], k[ok], eta_scale=1.0 if anchor is None else anchor[0],
                            anchor=None if anchor is None else anchor[1],
                            confidence=confidence)
    except ValueError:
        return nan, nan.copy(), nan.copy()
    if fit.dof < 1:
        return nan, nan.copy(), nan.copy()
    return fit.mean_band(grid)


# --- Biot studies (results/biot/{examples,cases}/{study}.json/.h5) ------------------------
#: Canonical metric -> accepted keys in a study's JSON.
BIOT_METRIC_KEYS = {
    "u_inf_mm": ("u_inf_mm", "u_max_mm", "u_inf", "u_mm"),
    "p_inf_kpa": ("p_inf_kpa", "p_inf_kPa", "p_max_kpa", "p_max_kPa", "p_inf", "p_kpa", "p_kPa"),
    "eta_min": ("eta_min", "porosity_min"),
    "eta_max": ("eta_max", "porosity_max"),
    "T_eq": ("T_eq", "t_eq", "T_equilibrium", "time_to_equilibrium"),
    "alpha_ck": ("alpha_ck", "alpha_CK", "exponent", "alpha"),
    "lambda_Pa": ("lambda_Pa", "lambda", "lam", "lame_lambda"),
    "mu_Pa": ("mu_Pa", "mu", "lame_mu"),
}
#: Canonical profile dataset -> accepted names in a study's HDF5.
BIOT_PROFILE_KEYS = {
    "x_nodes": ("x_nodes", "x_u", "nodes", "xn", "x_vertices"),
    "x_cells": ("x_cells", "x_p", "cells", "xc", "x_centres", "x_centers"),
    "times": ("profiles/t", "profiles/times", "times", "t", "time"),
    "u": ("profiles/u", "u", "displacement"),
    "p": ("profiles/p", "p", "pressure"),
    "eta": ("profiles/eta", "eta", "porosity"),
    "kappa": ("profiles/kappa", "kappa", "permeability"),
}


def _search(d: Mapping[str, Any], keys: Iterable[str]) -> Any:
    """First of ``keys`` at the top level or one level down (``metrics: {...}``)."""
    hit = _first(d, keys)
    if hit is not None:
        return hit
    for v in d.values():
        if isinstance(v, dict):
            hit = _first(v, keys)
            if hit is not None:
                return hit
    return None


def read_biot_metrics(path: str | os.PathLike) -> dict[str, float]:
    """Table-3/4 metrics of a study: ``u_inf_mm, p_inf_kpa, eta_min, eta_max, T_eq`` (+
    ``alpha_ck``, ``lambda_Pa``, ``mu_Pa`` when present); missing ones are NaN."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{p}: Biot result does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtifactError(f"{p}: not valid JSON: {exc}") from exc
    return {k: _num(_search(data, keys)) for k, keys in BIOT_METRIC_KEYS.items()}


@dataclass(frozen=True)
class BiotProfiles:
    """Profiles of one Biot study over time.

    Attributes
    ----------
    x_nodes : (M+1,) m; x_cells : (M,) m; times : (nt,) s
    u : (nt, M+1) displacement, m
    p : (nt, M) pressure, Pa
    eta : (nt, M) porosity, 1
    kappa : (nt, M) permeability, m^2 (or None)
    units : dict of the stored units
    """

    x_nodes: np.ndarray
    x_cells: np.ndarray
    times: np.ndarray
    u: np.ndarray
    p: np.ndarray
    eta: np.ndarray | None
    kappa: np.ndarray | None
    units: dict[str, str] = field(default_factory=dict)

    def index_at(self, t: float) -> int:
        """Index of the stored time closest to ``t`` (s)."""
        return int(np.argmin(np.abs(self.times - t)))


def read_biot_profiles(path: str | os.PathLike) -> BiotProfiles:
    """Read a study's HDF5 profiles (names from :data:`BIOT_PROFILE_KEYS`)."""
    art = read_artifact(path)
    by_base: dict[str, str] = {name: name for name in art.data}
    for name in art.data:
        if not name.startswith(("series/", "metrics/")):
            by_base.setdefault(name.rsplit("/", 1)[-1], name)

    def get(key: str, required: bool = True) -> tuple[np.ndarray | None, str]:
        for alias in BIOT_PROFILE_KEYS[key]:
            if alias in by_base:
                full = by_base[alias]
                return np.asarray(art.data[full], dtype=float), art.units.get(full, "")
        if required:
            raise ArtifactError(
                f"{path}: no {key} profile (tried {BIOT_PROFILE_KEYS[key]}; has "
                f"{sorted(art.data)})"
            )
        return None, ""

    units: dict[str, str] = {}
    arrays: dict[str, np.ndarray | None] = {}
    for key in BIOT_PROFILE_KEYS:
        arr, unit = get(key, required=key in ("times", "u", "p"))
        arrays[key] = arr
        units[key] = unit
    u, p = np.atleast_2d(arrays["u"]), np.atleast_2d(arrays["p"])
    xn = arrays["x_nodes"]
    if xn is None:
        xn = np.linspace(0.0, 1.0, u.shape[1])
    xc = arrays["x_cells"]
    if xc is None:
        xc = 0.5 * (xn[1:] + xn[:-1]) if xn.size == p.shape[1] + 1 else np.linspace(
            0.0, 1.0, p.shape[1]
        )
    return BiotProfiles(
        x_nodes=xn,
        x_cells=xc,
        times=np.atleast_1d(arrays["times"]),
        u=u,
        p=p,
        eta=None if arrays["eta"] is None else np.atleast_2d(arrays["eta"]),
        kappa=None if arrays["kappa"] is None else np.atleast_2d(arrays["kappa"]),
        units=units,
    )


# --- Stokes solves (results/{case}/flow/stokes_{snap}_{axis}.h5) --------------------------
STOKES_PATTERN = re.compile(r"^stokes_(?P<snap>\d\d(?:r\d)?)_(?P<axis>[xyz])\.h5$")


def read_attrs(path: str | os.PathLike) -> dict[str, Any]:
    """Root attributes of an HDF5 artifact without reading its datasets."""
    import h5py

    p = Path(path)
    try:
        with h5py.File(p, "r") as h5:
            out = {}
            for k, v in h5.attrs.items():
                out[k] = v.decode() if isinstance(v, bytes) else v
            return out
    except Exception as exc:  # h5py raises OSError/KeyError on damage
        raise ArtifactError(f"{p}: cannot read HDF5 attributes: {exc}") from exc


def _as_bool(v: Any) -> bool | None:
    if v is None:
        return None
    if isinstance(v, (bytes, str)):
        s = v.decode() if isinstance(v, bytes) else v
        return s.strip().lower() in ("true", "1", "yes")
    try:
        return bool(np.asarray(v).item())
    except (ValueError, TypeError):
        return None


def scan_solves(results_dir: str | os.PathLike, cases: Iterable[str]) -> pd.DataFrame:
    """One row per Stokes artifact found: ``case, snap, axis, converged, residual,
    iterations, readable, path`` (unreadable files have ``readable = False``)."""
    rows = []
    for case in cases:
        flow = Path(results_dir) / case / "flow"
        if not flow.is_dir():
            continue
        for f in sorted(flow.iterdir()):
            m = STOKES_PATTERN.match(f.name)
            if not m:
                continue
            row = {"case": case, "snap": m["snap"], "axis": m["axis"], "path": str(f)}
            try:
                attrs = read_attrs(f)
            except ArtifactError:
                row.update(converged=False, residual=np.nan, iterations=-1, readable=False)
            else:
                conv = _as_bool(attrs.get("converged"))
                row.update(
                    converged=bool(conv) if conv is not None else False,
                    residual=_num(attrs.get("residual")),
                    iterations=int(_num(attrs.get("iterations", -1)))
                    if math.isfinite(_num(attrs.get("iterations", -1)))
                    else -1,
                    readable=True,
                )
            rows.append(row)
    cols = ["case", "snap", "axis", "converged", "residual", "iterations", "readable", "path"]
    return pd.DataFrame(rows, columns=cols)
