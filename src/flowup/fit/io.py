"""I/O of the fit stage: the per-case table and the Carman-Kozeny fit artifacts.

* :func:`build_table` turns per-snapshot records into the canonical table (pure);
* :func:`write_table` writes it as CSV plus one HDF5 artifact (``flowup.io``);
* :func:`read_table` reads a table CSV/HDF5 -- also the paper's reference CSVs
  (``load_kPa``, ``phase``, ``K11_e7``...) -- into canonical column names;
* :func:`read_fit_table` reads a table as :func:`write_table` wrote it (the report's reader);
* :func:`write_fit` writes a :class:`~flowup.fit.carman_kozeny.CKFitSet` as JSON plus HDF5;
* :func:`read_fit` reads that JSON back into a :class:`FitArtifact` (the fits themselves,
  so a reader evaluates a law or its confidence band with the fit stage's own code).

Canonical table columns (SI; K in m^2/(Pa s))::

    case, snap, load_kpa, branch, removal_set, porosity,
    K11, K22, K33, K12, K13, K21, K23, K31, K32,
    converged, converged_x, converged_y, converged_z

plus the optional ``porosity_rule_I`` (after ``porosity``) and ``conventions`` (last).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flowup.fit.carman_kozeny import COMPONENTS, CKFit, CKFitSet, PowerLawFit, ReferenceState
from flowup.fit.units import SI_UNITS
from flowup.io import (
    ArtifactError,
    read_artifact,
    read_csv_table,
    read_json,
    write_artifact,
    write_atomic,
)
from flowup.io import provenance as _provenance

TENSOR_COLUMNS = ("K11", "K22", "K33", "K12", "K13", "K21", "K23", "K31", "K32")
_TENSOR_INDEX = {f"K{i + 1}{j + 1}": (i, j) for i in range(3) for j in range(3)}
TABLE_COLUMNS = (
    "case",
    "snap",
    "load_kpa",
    "branch",
    "removal_set",
    "porosity",
    *TENSOR_COLUMNS,
    "converged",
    "converged_x",
    "converged_y",
    "converged_z",
)
#: Optional columns, written when the records carry them: ``porosity_rule_I`` is the
#: rule-I porosity of the whole grid before trimming (the paper's tabulated eta matches it
#: at the paper's box size, docs/upscale.md); ``porosity`` (the fits' variable) is that of
#: the trimmed sample.
OPTIONAL_COLUMNS = ("porosity_rule_I",)
#: Optional text column, last: the conventions that produced the row's K
#: (``as-printed``, ``hybge-flow3d`` or ``mixed(...)``; docs/upscale.md)
CONVENTIONS_COLUMN = "conventions"
#: Optional text column, before ``conventions``: the ``flow.boundary`` of the row's solves
#: (``staircase``, ``subvoxel``, ``cutcell``; docs/flow.md)
BOUNDARY_COLUMN = "boundary"
_UNITS = {
    "case": "1",
    "snap": "1",
    "load_kpa": "kPa",
    "branch": "1",
    "removal_set": "1",
    "porosity": "1",
    "porosity_rule_I": "1",
    **{c: SI_UNITS for c in TENSOR_COLUMNS},
    "converged": "1",
    "converged_x": "1",
    "converged_y": "1",
    "converged_z": "1",
    "boundary": "1",
    "conventions": "1",
}
_ALIASES = {"load_kPa": "load_kpa", "phase": "branch", "load": "load_kpa"}
_E7_SUFFIX = "_e7"


class TableError(ValueError):
    """A table cannot be built or read; the message names the record/column/file."""


def build_table(records: Iterable[Mapping[str, Any]]) -> pd.DataFrame:
    """Canonical fit table from per-snapshot records (pure; records are not modified).

    Parameters
    ----------
    records : iterable of mapping
        One mapping per snapshot with keys

        ``load_kpa`` (float, kPa), ``branch`` (``"L"``/``"U"``), ``porosity`` (float, 1),
        ``K`` (3x3 tensor, or 3 diagonal values, in m^2/(Pa s); off-diagonals NaN when only
        the diagonal is given), ``converged`` (bool, or 3 per-axis bools x, y, z); optional
        ``removal_set`` (int, 0 = none), ``case`` (str), ``snap`` (str), ``porosity_rule_I``
        (float), ``boundary`` (str) and ``conventions`` (str), written as the last two
        columns.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TABLE_COLUMNS`, rows sorted as given. ``converged`` is the
        conjunction of the per-axis flags; non-converged axes keep whatever K the
        upscale stage delivered (fits drop non-converged rows).
    """
    rows = []
    for n, rec in enumerate(records):
        missing = [k for k in ("load_kpa", "branch", "porosity", "K", "converged") if k not in rec]
        if missing:
            raise TableError(f"record {n}: missing key(s) {missing}")
        K = np.asarray(rec["K"], dtype=float)
        if K.shape == (3,):
            full = np.full((3, 3), np.nan)
            full[np.diag_indices(3)] = K
            K = full
        if K.shape != (3, 3):
            raise TableError(f"record {n}: K must be 3x3 or 3 diagonal values, got {K.shape}")
        conv = np.asarray(rec["converged"], dtype=bool).ravel()
        if conv.size == 1:
            conv = np.repeat(conv, 3)
        if conv.size != 3:
            raise TableError(f"record {n}: converged must be a bool or 3 per-axis bools")
        branch = str(rec["branch"])
        if branch not in ("L", "U"):
            raise TableError(f"record {n}: branch must be 'L' or 'U', got {branch!r}")
        row: dict[str, Any] = {
            "case": str(rec.get("case", "")),
            "snap": str(rec.get("snap", "")),
            "load_kpa": float(rec["load_kpa"]),
            "branch": branch,
            "removal_set": int(rec.get("removal_set", 0) or 0),
            "porosity": float(rec["porosity"]),
        }
        for name in OPTIONAL_COLUMNS:
            if name in rec:
                row[name] = float(rec[name])
        for name, (i, j) in _TENSOR_INDEX.items():
            row[name] = float(K[i, j])
        row["converged"] = bool(conv.all())
        row["converged_x"], row["converged_y"], row["converged_z"] = (bool(c) for c in conv)
        for name in (BOUNDARY_COLUMN, CONVENTIONS_COLUMN):
            if name in rec:
                row[name] = str(rec[name])
        rows.append(row)
    optional = [c for c in OPTIONAL_COLUMNS if any(c in r for r in rows)]
    cols = list(TABLE_COLUMNS)
    for c in optional:
        cols.insert(cols.index("porosity") + 1, c)
    cols += [c for c in (BOUNDARY_COLUMN, CONVENTIONS_COLUMN) if any(c in r for r in rows)]
    return pd.DataFrame(rows, columns=cols)


def write_table(
    df: pd.DataFrame,
    csv_path: str | os.PathLike,
    h5_path: str | os.PathLike,
    provenance: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """Write a fit table as CSV and as one HDF5 artifact.

    Parameters
    ----------
    df : pandas.DataFrame
        Table from :func:`build_table` (SI units). Not modified.
    csv_path, h5_path : path-like
        Targets; the CSV is written to a temporary name and renamed.
    provenance : mapping, optional
        Output of :func:`flowup.io.provenance` (root attributes of the HDF5).

    Returns
    -------
    (Path, Path)
        The CSV and HDF5 paths.

    Notes
    -----
    HDF5 layout: one dataset per column under ``table/`` (strings as bytes, booleans as
    ``bool``), plus ``K`` (n, 3, 3) in m^2/(Pa s); root attr ``columns`` (JSON list).
    """
    missing = [c for c in TABLE_COLUMNS if c not in df.columns]
    if missing:
        raise TableError(f"table lacks column(s) {missing}")
    csv_path, h5_path = Path(csv_path), Path(h5_path)
    write_atomic(csv_path, lambda tmp: df.to_csv(tmp, index=False, float_format="%.10g"))
    datasets: dict[str, tuple[Any, str]] = {}
    for col in df.columns:
        values = df[col].to_numpy()
        if values.dtype == object:
            values = np.asarray([str(v) for v in values], dtype="U")
        datasets[f"table/{col}"] = (values, _UNITS.get(col, "1"))
    K = np.empty((len(df), 3, 3))
    for name, (i, j) in _TENSOR_INDEX.items():
        K[:, i, j] = df[name].to_numpy(dtype=float)
    datasets["K"] = (K, SI_UNITS)
    write_artifact(
        h5_path,
        datasets,
        attrs={"columns": list(df.columns), "n_rows": len(df), "K_units": SI_UNITS},
        provenance_attrs=provenance if provenance is not None else _provenance(),
    )
    return csv_path, h5_path


def normalize_columns(df: pd.DataFrame, source: str = "table") -> pd.DataFrame:
    """Canonical column names for a table read from elsewhere (returns a new frame).

    ``load_kPa``/``load`` -> ``load_kpa``, ``phase`` -> ``branch``; a column ``X_e7`` is
    renamed ``X`` and multiplied by 1e-7 (the paper's CSVs list ``K x 1e7``).

    Raises
    ------
    TableError
        Naming ``source`` and the missing columns if ``porosity``, ``K11``, ``K22`` or
        ``K33`` are absent.
    """
    out = df.copy()
    rename = {c: _ALIASES[c] for c in out.columns if c in _ALIASES and _ALIASES[c] not in out}
    out = out.rename(columns=rename)
    for col in list(out.columns):
        if isinstance(col, str) and col.endswith(_E7_SUFFIX):
            base = col[: -len(_E7_SUFFIX)]
            if base in out.columns:
                raise TableError(f"{source}: both {base!r} and {col!r} present")
            out[base] = pd.to_numeric(out[col], errors="coerce") * 1e-7
            out = out.drop(columns=col)
    missing = [c for c in ("porosity", *COMPONENTS) if c not in out.columns]
    if missing:
        raise TableError(
            f"{source}: missing column(s) {missing} (has: {list(df.columns)}); "
            "need porosity, K11, K22, K33 (or K11_e7... scaled by 1e7)"
        )
    for col in ("branch", "case", "snap", BOUNDARY_COLUMN, CONVENTIONS_COLUMN):
        if col in out.columns:
            out[col] = pd.Series(
                [None if pd.isna(v) else str(v) for v in out[col]], index=out.index, dtype=object
            )
    return out


def read_table(path: str | os.PathLike) -> pd.DataFrame:
    """Read a table (CSV or fit-stage HDF5) into canonical columns.

    Raises
    ------
    TableError
        If the file is missing or lacks required columns (message names the file).
    """
    p = Path(path)
    if not p.exists():
        raise TableError(f"{p}: table does not exist")
    if p.suffix.lower() in (".h5", ".hdf5"):
        art = read_artifact(p)
        cols = {k[len("table/"):]: v for k, v in art.data.items() if k.startswith("table/")}
        if not cols:
            raise TableError(f"{p}: no 'table/' datasets (not a fit-stage table?)")
        df = pd.DataFrame(cols)
    else:
        try:
            df = pd.read_csv(p)
        except Exception as exc:  # pandas raises several parser errors
            raise TableError(f"{p}: cannot parse CSV: {exc}") from exc
    return normalize_columns(df, source=str(p))


#: Text columns of a written table (read back as str, so that snap ``01`` stays ``01``).
_TEXT_COLUMNS = ("case", "snap", "branch", BOUNDARY_COLUMN, CONVENTIONS_COLUMN)


def read_fit_table(path: str | os.PathLike) -> pd.DataFrame:
    """Read ``results/{case}/fit/table.csv`` as :func:`write_table` wrote it.

    Unlike :func:`read_table` (which also accepts the paper's CSVs), no column is renamed
    or rescaled: the columns are :data:`TABLE_COLUMNS` plus the optional ones.

    Parameters
    ----------
    path : path-like
        The table CSV.

    Returns
    -------
    pandas.DataFrame
        Columns as written (K in m^2/(Pa s)); ``case``, ``snap``, ``branch`` as str,
        ``converged*`` as bool.

    Raises
    ------
    TableError
        Naming the file when it is missing, unparsable or lacks a column of
        :data:`TABLE_COLUMNS`.
    """
    p = Path(path)
    dtype = dict.fromkeys(_TEXT_COLUMNS, str)
    df = read_csv_table(p, "fit-stage", TABLE_COLUMNS, dtype=dtype, error=TableError)
    for col in ("converged", "converged_x", "converged_y", "converged_z"):
        if df[col].dtype != bool:
            raise TableError(f"{p}: column {col!r} is not boolean (True/False)")
    return df


def _fit_datasets(prefix: str, fit: PowerLawFit, units: str) -> dict[str, tuple[Any, str]]:
    return {
        f"{prefix}/prefactor": (fit.prefactor, units),
        f"{prefix}/prefactor_se": (fit.prefactor_se, units),
        f"{prefix}/prefactor_ci": (np.asarray(fit.prefactor_ci), units),
        f"{prefix}/log_prefactor_se": (fit.log_prefactor_se, "1"),
        f"{prefix}/exponent": (fit.exponent, "1"),
        f"{prefix}/exponent_se": (fit.exponent_se, "1"),
        f"{prefix}/exponent_ci": (np.asarray(fit.exponent_ci), "1"),
        f"{prefix}/eta_scale": (fit.eta_scale, "1"),
        f"{prefix}/r2": (fit.r2, "1"),
        f"{prefix}/rmse_log": (fit.rmse_log, "1"),
        f"{prefix}/n": (fit.n, "1"),
        f"{prefix}/dof": (fit.dof, "1"),
        f"{prefix}/anchored": (fit.anchored, "1"),
    }


def _ckfit_datasets(prefix: str, fit: CKFit, units: str) -> dict[str, tuple[Any, str]]:
    out = _fit_datasets(f"{prefix}/raw", fit.raw, units)
    if fit.normalized is not None:
        out.update(_fit_datasets(f"{prefix}/normalized", fit.normalized, units))
    return out


def json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def fit_to_json(fit_result: CKFitSet, units: str = SI_UNITS) -> dict[str, Any]:
    """JSON-ready dictionary of a fit set (NaN -> null); adds ``units``."""
    return json_safe({**fit_result.to_dict(), "units": units})


def write_fit(
    fit_result: CKFitSet,
    json_path: str | os.PathLike,
    h5_path: str | os.PathLike,
    provenance: Mapping[str, Any] | None = None,
    units: str = SI_UNITS,
) -> tuple[Path, Path]:
    """Write a Carman-Kozeny fit set as JSON and as one HDF5 artifact.

    Parameters
    ----------
    fit_result : CKFitSet
        From :func:`flowup.fit.fit_table`.
    json_path, h5_path : path-like
        Targets (JSON written to a temporary name and renamed).
    provenance : mapping, optional
        Output of :func:`flowup.io.provenance`; also embedded in the JSON.
    units : str
        Units of the conductivities (and prefactors) of the fitted table.

    Returns
    -------
    (Path, Path)

    Notes
    -----
    HDF5 layout: ``mean/{raw,normalized}/{prefactor, prefactor_se, prefactor_ci,
    log_prefactor_se, exponent, exponent_se, exponent_ci, eta_scale, r2, rmse_log, n, dof,
    anchored}``, the same under ``components/K11..K33/`` and ``branches/L|U/``; root attrs
    ``C1, alpha1, C2, alpha2, eta0, K0, n_rows, n_excluded, K_units, mean_of`` (the
    diagonal entries the mean fit averages, e.g. ``"K11,K22,K33"``).
    """
    prov = dict(provenance) if provenance is not None else _provenance()
    summary = fit_to_json(fit_result, units)
    json_path, h5_path = Path(json_path), Path(h5_path)
    text = json.dumps({**summary, "provenance": prov}, indent=2, sort_keys=False)
    write_atomic(json_path, lambda tmp: tmp.write_text(text))
    datasets = _ckfit_datasets("mean", fit_result.mean, units)
    for name, fit in fit_result.components.items():
        datasets.update(_ckfit_datasets(f"components/{name}", fit, units))
    for name, fit in fit_result.branches.items():
        datasets.update(_ckfit_datasets(f"branches/{name}", fit, units))
    attrs = {k: summary[k] for k in ("C1", "alpha1", "C2", "alpha2", "eta0", "K0")}
    attrs.update(n_rows=fit_result.n_rows, n_excluded=fit_result.n_excluded, K_units=units,
                 mean_of=",".join(fit_result.mean_of))
    attrs = {k: (float("nan") if v is None else v) for k, v in attrs.items()}
    write_artifact(h5_path, datasets, attrs=attrs, provenance_attrs=prov)
    return json_path, h5_path


@dataclass(frozen=True)
class FitArtifact:
    """``ck_fit.json`` read back: the fits of :func:`flowup.fit.fit_table` and their units.

    Attributes
    ----------
    fits : CKFitSet
        Every fit with all its statistics (prefactors in ``units``), so that
        :meth:`~flowup.fit.carman_kozeny.PowerLawFit.mean_band` gives the confidence band.
    units : str
        Units of the conductivities and prefactors (``m^2/(Pa s)`` in the workflow).
    provenance : dict
        The provenance written with the fit.
    path : Path
        The file read.
    """

    fits: CKFitSet
    units: str
    provenance: Mapping[str, Any]
    path: Path

    @property
    def mean(self) -> CKFit:
        """The fit of the mean of the diagonal (the paper's Table 2)."""
        return self.fits.mean


_POWER_LAW_FIELDS = tuple(f.name for f in dataclasses.fields(PowerLawFit))


def _number(value: Any) -> float:
    """JSON number; ``null`` (how :func:`json_safe` writes NaN) -> NaN."""
    return float("nan") if value is None else float(value)


def _power_law(rec: Mapping[str, Any], where: str) -> PowerLawFit:
    missing = [k for k in _POWER_LAW_FIELDS if k not in rec]
    if missing:
        raise KeyError(f"{where}: missing {missing}")
    kw: dict[str, Any] = {k: rec[k] for k in _POWER_LAW_FIELDS}
    for k in ("prefactor", "exponent", "eta_scale", "log_prefactor_se", "exponent_se", "r2",
              "rmse_log", "confidence", "log_porosity_mean"):
        kw[k] = _number(kw[k])
    for k in ("prefactor_ci", "exponent_ci"):
        lo, hi = kw[k]
        kw[k] = (_number(lo), _number(hi))
    kw.update(n=int(kw["n"]), dof=int(kw["dof"]), anchored=bool(kw["anchored"]))
    return PowerLawFit(**kw)


def _ck(rec: Mapping[str, Any], where: str) -> CKFit:
    norm = rec["normalized"]
    return CKFit(
        raw=_power_law(rec["raw"], f"{where}.raw"),
        normalized=None if norm is None else _power_law(norm, f"{where}.normalized"),
        eta0=None if rec["eta0"] is None else float(rec["eta0"]),
        K0=None if rec["K0"] is None else float(rec["K0"]),
    )


def read_fit(path: str | os.PathLike) -> FitArtifact:
    """Read ``ck_fit.json`` as :func:`write_fit` wrote it.

    Parameters
    ----------
    path : path-like
        The JSON file.

    Returns
    -------
    FitArtifact

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file when it is missing, not JSON, or lacks a key :func:`write_fit`
        writes (the message names the key).
    """
    p = Path(path)
    data = read_json(p, "fit")
    try:
        ref = data["reference"]
        fits = CKFitSet(
            mean=_ck(data["mean"], "mean"),
            components={k: _ck(v, f"components.{k}") for k, v in data["components"].items()},
            branches={k: _ck(v, f"branches.{k}") for k, v in data["branches"].items()},
            reference=None if ref is None else ReferenceState(
                porosity=float(ref["porosity"]),
                K_diag=tuple(float("nan") if k is None else float(k)  # type: ignore[arg-type]
                             for k in ref["K_diag"]),
            ),
            n_rows=int(data["n_rows"]),
            n_excluded=int(data["n_excluded"]),
            # fits written before the key existed averaged all three entries
            mean_of=tuple(str(c) for c in data.get("mean_of", COMPONENTS)),
        )
        return FitArtifact(fits=fits, units=str(data["units"]),
                           provenance=dict(data["provenance"]), path=p)
    except KeyError as exc:
        raise ArtifactError(f"{p}: not a fit written by flowup.fit.io.write_fit "
                            f"(missing key {exc})") from None
    except (TypeError, ValueError, AttributeError) as exc:
        raise ArtifactError(f"{p}: malformed fit: {exc}") from exc


def record_from_conductivity(path: str | os.PathLike, case: str = "") -> dict[str, Any]:
    """Table record of one upscale artifact (``results/{case}/upscale/K_{snap}.h5``).

    Axes that were not solved carry NaN conductivity and count as converged (nothing
    failed there); a solved axis that did not converge marks the row ``converged=False``.
    """
    art = read_artifact(path, names=["K", "K_diag", "porosity", "porosity_rule_I", "converged",
                                     "solved"])
    solved = np.asarray(art["solved"], dtype=bool)
    K = np.asarray(art["K"], dtype=float).copy()
    diag = np.asarray(art["K_diag"], dtype=float)
    K[np.diag_indices(3)] = np.where(solved, diag, np.nan)
    conv = np.where(solved, np.asarray(art["converged"], dtype=bool), True)
    return {
        "case": case,
        "snap": str(art.attrs.get("snap", "")),
        "load_kpa": float(art.attrs["load_kpa"]),
        "branch": str(art.attrs["branch"]),
        "removal_set": int(art.attrs.get("removal_set", 0) or 0),
        "porosity": float(art["porosity"]),
        **({"porosity_rule_I": float(art.data["porosity_rule_I"])}
           if "porosity_rule_I" in art.data else {}),
        "K": K,
        "converged": conv,
        # artifacts written before the key existed were all made with the printed formulas
        "conventions": str(art.attrs.get("conventions", "as-printed")),
        # ... and with the rule-I (staircase) walls
        "boundary": str(art.attrs.get("boundary", "staircase")),
    }
