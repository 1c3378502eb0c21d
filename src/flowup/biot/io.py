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
from pathlib import Path
from typing import Any

import numpy as np

from flowup.biot.solver import SERIES_UNITS, BiotResult, metrics
from flowup.io import provenance as _provenance
from flowup.io import read_artifact, write_artifact, write_atomic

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


def read_result(path: str | os.PathLike) -> dict[str, Any]:
    """Read a Biot artifact back: ``{"data": {...}, "units": {...}, "attrs": {...}}``."""
    art = read_artifact(path)
    return {"data": art.data, "units": art.units, "attrs": art.attrs}
