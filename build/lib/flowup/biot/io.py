"""I/O of the Biot stage: one HDF5 artifact per run (via :func:`flowup.io.write_artifact`).

Layout (SI units on every dataset)::

    x_nodes [m] (M+1,)          x_cells [m] (M,)
    profiles/t [s] (S,)         profiles/step [1] (S,)
    profiles/u [m] (S, M+1)     profiles/p [Pa] (S, M)
    profiles/eta [1] (S, M)     profiles/kappa [m^2] (S, M)     profiles/q [m/s] (S, M+1)
    series/<name> (N+1,)        per-step scalars (see BiotResult.series)
    metrics/<name>              u_inf_mm [mm], p_inf_kpa [kPa], eta_min, eta_max [1],
                                T_eq [s] (NaN if not reached), t_at [s], mass_balance_error [m]

Root attributes: ``parameters`` (JSON of BiotParameters), ``permeability`` (JSON),
``picard`` (JSON), ``method``, ``metrics`` (JSON), ``study`` (JSON, if given), provenance.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowup.biot.solver import SERIES_UNITS, BiotResult, metrics
from flowup.io import ArtifactError, read_artifact, read_json, write_artifact, write_atomic
from flowup.io import provenance as _provenance

_METRIC_UNITS = {
    "t_at": "s",
    "u_inf_mm": "mm",
    "p_inf_kpa": "kPa",
    "eta_min": "1",
    "eta_max": "1",
    "T_eq": "s",
    "mass_balance_error": "m",
    "picard_max_iterations": "1",
    "extrapolated_steps": "1",
}


def write_result(
    result: BiotResult,
    path: str | os.PathLike,
    provenance: Mapping[str, Any] | None = None,
    study: Mapping[str, Any] | None = None,
) -> Path:
    """Write a Biot run as one HDF5 artifact (layout in the module docstring).

    Parameters
    ----------
    result : BiotResult
        From :func:`flowup.biot.simulate`.
    path : path-like
        Target ``.h5`` (written atomically).
    provenance : mapping, optional
        Output of :func:`flowup.io.provenance` (default: computed without a case).
    study : mapping, optional
        The validated study config (``Study.config``), stored as a JSON attribute.

    Returns
    -------
    Path
    """
    m = metrics(result)
    datasets: dict[str, tuple[Any, str]] = {
        "x_nodes": (result.x_nodes, "m"),
        "x_cells": (result.x_cells, "m"),
        "profiles/t": (result.times, "s"),
        "profiles/step": (result.steps, "1"),
        "profiles/u": (result.u, "m"),
        "profiles/p": (result.p, "Pa"),
        "profiles/eta": (result.eta, "1"),
        "profiles/kappa": (result.kappa, "m^2"),
        "profiles/q": (result.q, "m/s"),
    }
    for name, values in result.series.items():
        datasets[f"series/{name}"] = (values, SERIES_UNITS[name])
    for name, value in m.items():
        datasets[f"metrics/{name}"] = (np.nan if value is None else value, _METRIC_UNITS[name])
    attrs = {
        "parameters": result.params.to_dict(),
        "permeability": dict(result.permeability),
        "picard": dataclasses.asdict(result.picard),
        "method": result.method,
        "metrics": m,
    }
    if study is not None:
        attrs["study"] = dict(study)
    return write_artifact(
        path,
        datasets,
        attrs=attrs,
        provenance_attrs=provenance if provenance is not None else _provenance(),
    )


def write_metrics(
    result: BiotResult,
    json_path: str | os.PathLike,
    provenance: Mapping[str, Any] | None = None,
    name: str | None = None,
) -> Path:
    """Write :func:`flowup.biot.metrics` of a run as JSON (atomically).

    The object has the keys of ``flowup biot --json`` (``u_inf_mm``, ``p_inf_kpa``,
    ``eta_min``, ``eta_max``, ``T_eq``, ...), plus ``study`` (``name``), ``lambda_Pa``,
    ``mu_Pa``, ``alpha_ck`` (Carman-Kozeny exponent, if any) and ``provenance``.
    """
    m = metrics(result)
    obj: dict[str, Any] = {"study": name, **m,
                           "lambda_Pa": result.params.lame_lambda,
                           "mu_Pa": result.params.lame_mu,
                           "alpha_ck": result.permeability.get("exponent"),
                           "provenance": dict(provenance) if provenance is not None
                           else _provenance()}
    text = json.dumps(obj, indent=2, default=str)
    return write_atomic(json_path, lambda tmp: tmp.write_text(text))


@dataclass(frozen=True)
class BiotProfiles:
    """A Biot artifact read back (:func:`read_result`): profiles over the stored times.

    Attributes
    ----------
    x_nodes : numpy.ndarray
        (M+1,) m.
    x_cells : numpy.ndarray
        (M,) m.
    times : numpy.ndarray
        (S,) s, the stored times.
    u : numpy.ndarray
        (S, M+1) displacement, m.
    p : numpy.ndarray
        (S, M) pressure, Pa.
    eta : numpy.ndarray
        (S, M) porosity, 1.
    kappa : numpy.ndarray
        (S, M) permeability, m^2.
    q : numpy.ndarray
        (S, M+1) Darcy flux, m/s.
    series : dict of str to numpy.ndarray
        Per-step scalars (``series/<name>``).
    metrics : dict of str to float
        ``metrics/<name>`` (T_eq NaN if not reached).
    units : dict of str to str
        Units by field name (``"u"``, ``"p"``, ..., ``"x_nodes"``) and by dataset path.
    attrs : dict
        Root attributes (parameters, permeability, provenance ...).
    """

    x_nodes: np.ndarray
    x_cells: np.ndarray
    times: np.ndarray
    u: np.ndarray
    p: np.ndarray
    eta: np.ndarray
    kappa: np.ndarray
    q: np.ndarray
    series: Mapping[str, np.ndarray]
    metrics: Mapping[str, float]
    units: Mapping[str, str]
    attrs: Mapping[str, Any]

    def index_at(self, t: float) -> int:
        """Index of the stored time closest to ``t`` (s)."""
        return int(np.argmin(np.abs(self.times - t)))


#: Field of :class:`BiotProfiles` -> dataset written by :func:`write_result`.
PROFILE_DATASETS = {
    "x_nodes": "x_nodes",
    "x_cells": "x_cells",
    "times": "profiles/t",
    "u": "profiles/u",
    "p": "profiles/p",
    "eta": "profiles/eta",
    "kappa": "profiles/kappa",
    "q": "profiles/q",
}


def read_result(path: str | os.PathLike) -> BiotProfiles:
    """Read a Biot artifact written by :func:`write_result`.

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file when it is missing, damaged or lacks a dataset of the layout.
    """
    art = read_artifact(path)
    fields = {k: np.asarray(art[name], dtype=float) for k, name in PROFILE_DATASETS.items()}
    units = {**art.units, **{k: art.units.get(name, "") for k, name in PROFILE_DATASETS.items()}}
    series = {k[len("series/"):]: np.asarray(v) for k, v in art.data.items()
              if k.startswith("series/")}
    mets = {k[len("metrics/"):]: float(v) for k, v in art.data.items()
            if k.startswith("metrics/")}
    return BiotProfiles(**fields, series=series, metrics=mets, units=units,
                        attrs=dict(art.attrs))


@dataclass(frozen=True)
class BiotMetrics:
    """The JSON of :func:`write_metrics` read back (:func:`read_metrics`).

    Attributes
    ----------
    study : str
        Name of the study.
    t_at : float
        Time of the metrics, s.
    u_inf_mm, p_inf_kpa : float
        Max norms of displacement (mm) and pressure (kPa) at ``t_at``.
    eta_min, eta_max : float
        Porosity range at ``t_at``, 1.
    T_eq : float
        Time to equilibrium, s (NaN if not reached).
    lambda_Pa, mu_Pa : float
        Lame parameters of the study, Pa.
    alpha_ck : float
        Carman-Kozeny exponent of the permeability (NaN when it is not a Carman-Kozeny law).
    """

    study: str
    t_at: float
    u_inf_mm: float
    p_inf_kpa: float
    eta_min: float
    eta_max: float
    T_eq: float
    lambda_Pa: float
    mu_Pa: float
    alpha_ck: float


def read_metrics(path: str | os.PathLike) -> BiotMetrics:
    """Read the JSON written by :func:`write_metrics`.

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file when it is missing, not JSON or lacks a key.
    """
    p = Path(path)
    data = read_json(p, "Biot result")
    names = [f.name for f in dataclasses.fields(BiotMetrics)]
    try:
        values = {k: data[k] for k in names}
    except (KeyError, TypeError):
        missing = [k for k in names if not isinstance(data, dict) or k not in data]
        raise ArtifactError(f"{p}: not written by flowup.biot.io.write_metrics "
                            f"(missing {missing})") from None
    try:
        return BiotMetrics(study=str(values.pop("study")),
                           **{k: float("nan") if v is None else float(v)
                              for k, v in values.items()})
    except (TypeError, ValueError) as exc:
        raise ArtifactError(f"{p}: malformed Biot result: {exc}") from exc
