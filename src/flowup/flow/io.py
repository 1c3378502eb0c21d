"""Artifact I/O of the flow stage.

Two artifacts per solve: the full solution (:func:`write_stokes`; the workflow keeps it
only for the snapshots in ``flow.keep_fields``, docs/artifacts.md) and its small summary
(:func:`write_stokes_summary`, layout in :data:`SUMMARY_LAYOUT`).

Layout of the full solution (through :func:`flowup.io.write_artifact`)::

    pressure            (nx, ny, nz)      Pa     NaN outside the solved fluid cells
    velocity/x          (nx+1, ny, nz)    m/s    staggered, face-normal component
    velocity/y          (nx, ny+1, nz)    m/s
    velocity/z          (nx, ny, nz+1)    m/s
    fluid               (nx, ny, nz)      bool   cells of the solved fluid
    residual_history    (n,)              1      relative residual per iteration
    voxel_size          (3,)              m      cell edges (h_x, h_y, h_z)
    @converged @residual @iterations @method @axis @viscosity @seconds
    @periodic @driving @n_unknowns @peak_memory_mb @setup_seconds @attempts @timings
    velocity/@shape_x, @shape_y, @shape_z, @convention

Artifacts written before per-axis spacing have a scalar root attribute ``@voxel_size``
instead of the dataset; the readers accept both (:func:`flowup.pore.io.voxel_size_of`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flowup.flow.result import StokesResult
from flowup.flow.summary import FlowSlice, StokesSummary, summarize
from flowup.io import ArtifactError, read_artifact, write_artifact, write_atomic
from flowup.pore.io import voxel_size_of

_AXES = ("x", "y", "z")
_CONVENTION = (
    "component d on faces normal to d; face m along d at coordinate m*voxel_size[d] separates "
    "cell m-1 from cell m; inflow: inlet = face 0 along axis, outlet = last face; "
    "periodic: last face = copy of face 0"
)


def write_stokes(
    result: StokesResult,
    path: str | os.PathLike,
    provenance_attrs: Mapping[str, Any] | None = None,
    extra_attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Write a Stokes solution atomically (see module docstring for the layout).

    Parameters
    ----------
    result : StokesResult
        The solve to store (a non-converged result is stored as such, with
        ``converged = False``; callers decide whether that is acceptable).
    path : path-like
        Target file.
    provenance_attrs : mapping, optional
        Output of :func:`flowup.io.provenance`.
    extra_attrs : mapping, optional
        More root attributes (e.g. the case or config values).
    """
    datasets = {
        "pressure": (np.asarray(result.pressure, dtype=np.float64), "Pa"),
        "fluid": (np.asarray(result.fluid, dtype=bool), "1"),
        "residual_history": (np.asarray(result.residual_history, dtype=np.float64), "1"),
        "voxel_size": (np.asarray(result.voxel_size, dtype=np.float64).reshape(3), "m"),
    }
    for d, name in enumerate(_AXES):
        datasets[f"velocity/{name}"] = (np.asarray(result.velocity[d], dtype=np.float64),
                                        "m/s")
    attrs = _root_attrs(result, extra_attrs)
    group = {"velocity": {"convention": _CONVENTION,
                          **{f"shape_{n}": list(np.shape(result.velocity[d]))
                             for d, n in enumerate(_AXES)}}}
    return write_artifact(path, datasets, attrs=attrs, provenance_attrs=provenance_attrs,
                          group_attrs=group)


def _root_attrs(result: StokesResult, extra_attrs: Mapping[str, Any] | None) -> dict[str, Any]:
    """Root attributes shared by the full artifact and its summary."""
    return {
        "converged": bool(result.converged),
        "residual": float(result.residual),
        "iterations": int(result.iterations),
        "method": str(result.method),
        "axis": int(result.axis),
        "viscosity": float(result.viscosity),
        "seconds": float(result.seconds),
        "periodic": bool(result.periodic),
        "driving": float(result.driving),
        "n_unknowns": int(result.n_unknowns),
        "peak_memory_mb": float(result.peak_memory_mb),
        "setup_seconds": float(result.setup_seconds),
        "attempts": json.dumps(list(result.attempts)),
        "timings": json.dumps({k: float(v) for k, v in result.timings.items()}),
        **dict(extra_attrs or {}),
    }


def read_stokes(path: str | os.PathLike) -> StokesResult:
    """Read a file written by :func:`write_stokes`.

    Raises
    ------
    flowup.io.ArtifactError
        If the file is missing, damaged, or lacks a required dataset or attribute.
    """
    names = ["pressure", "fluid", "residual_history"] + [f"velocity/{n}" for n in _AXES]
    art = read_artifact(path)
    a = art.attrs
    need = ("converged", "residual", "iterations", "method", "axis", "viscosity", "seconds")
    missing = [k for k in need if k not in a] + [n for n in names if n not in art.data]
    if "voxel_size" not in a and "voxel_size" not in art.data:
        missing.append("voxel_size")
    if missing:
        raise ArtifactError(f"{art.path}: not a Stokes artifact (missing attrs {missing})")
    attempts = a.get("attempts", "[]")
    try:
        attempts_t = tuple(json.loads(attempts)) if isinstance(attempts, str) else ()
    except json.JSONDecodeError:
        attempts_t = (str(attempts),)
    return StokesResult(
        pressure=np.asarray(art["pressure"], dtype=np.float64),
        velocity=tuple(np.asarray(art[f"velocity/{n}"], dtype=np.float64)
                       for n in _AXES),  # type: ignore[arg-type]
        fluid=np.asarray(art["fluid"], dtype=bool),
        axis=int(a["axis"]),
        periodic=bool(a.get("periodic", False)),
        driving=float(a.get("driving", np.nan)),
        voxel_size=voxel_size_of(art),
        viscosity=float(a["viscosity"]),
        iterations=int(a["iterations"]),
        residual=float(a["residual"]),
        converged=bool(a["converged"]),
        seconds=float(a["seconds"]),
        residual_history=np.atleast_1d(np.asarray(art["residual_history"], dtype=float)),
        method=str(a["method"]),
        n_unknowns=int(a.get("n_unknowns", 0)),
        peak_memory_mb=float(a.get("peak_memory_mb", np.nan)),
        setup_seconds=float(a.get("setup_seconds", 0.0)),
        attempts=attempts_t,
        timings=_json_dict(a.get("timings", "{}")),
    )


def _json_dict(value: Any) -> dict:
    try:
        out = json.loads(value) if isinstance(value, str) else {}
    except json.JSONDecodeError:
        return {}
    return out if isinstance(out, dict) else {}


# --- the permanent summary (results/{case}/flow/stokes_{snap}_{axis}.h5) ------------------
#: Layout of the summary artifact written by :func:`write_stokes_summary`.
SUMMARY_LAYOUT = """\
    residual_history    (n,)              1      relative residual per iteration
    velocity_mean       (3,)              m/s    superficial mean of the cell-centred velocity
    pressure_mean       ()                Pa     mean over the solved cells
    pressure_profile    (n_axis,)         Pa     mean per cross-section normal to the axis
    flux_profile        (n_axis+1,)       m/s    superficial mean axial face velocity per plane
    fluid_fraction      ()                1
    slices/{x,y,z}/fluid, speed, pressure        mid-plane normal to x/y/z (bool, float32
                                                 m/s, float32 Pa); group attr @index
    the root attributes of the full artifact, plus @summary = true and @shape"""


def write_stokes_summary(
    summary: StokesSummary,
    result: StokesResult,
    path: str | os.PathLike,
    provenance_attrs: Mapping[str, Any] | None = None,
    extra_attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Write the small, permanent summary of a solve (layout: :data:`SUMMARY_LAYOUT`).

    Parameters
    ----------
    summary : StokesSummary
        From :func:`flowup.flow.summary.summarize` of ``result``.
    result : StokesResult
        The solve (for its residual history and root attributes).
    path : path-like
        Target file.
    provenance_attrs, extra_attrs : mapping, optional
        As for :func:`write_stokes`.
    """
    datasets: dict[str, tuple[Any, str]] = {
        "residual_history": (np.asarray(result.residual_history, dtype=np.float64), "1"),
        "velocity_mean": (np.asarray(summary.velocity_mean, dtype=np.float64), "m/s"),
        "pressure_mean": (float(summary.pressure_mean), "Pa"),
        "pressure_profile": (np.asarray(summary.pressure_profile, dtype=np.float64), "Pa"),
        "flux_profile": (np.asarray(summary.flux_profile, dtype=np.float64), "m/s"),
        "fluid_fraction": (float(summary.fluid_fraction), "1"),
        "voxel_size": (np.asarray(result.voxel_size, dtype=np.float64).reshape(3), "m"),
    }
    groups: dict[str, dict[str, Any]] = {}
    for normal, sl in summary.slices.items():
        g = f"slices/{_AXES[normal]}"
        datasets[f"{g}/fluid"] = (np.asarray(sl.fluid, dtype=bool), "bool")
        datasets[f"{g}/speed"] = (np.asarray(sl.speed, dtype=np.float32), "m/s")
        datasets[f"{g}/pressure"] = (np.asarray(sl.pressure, dtype=np.float32), "Pa")
        groups[g] = {"index": int(sl.index), "normal": int(normal)}
    attrs = _root_attrs(result, extra_attrs)
    attrs.update(summary=True, shape=list(summary.shape))
    return write_artifact(path, datasets, attrs=attrs, provenance_attrs=provenance_attrs,
                          group_attrs=groups)


def read_stokes_summary(path: str | os.PathLike) -> StokesSummary:
    """Read a summary written by :func:`write_stokes_summary`; a full-field artifact
    (:func:`write_stokes`) is summarized on the fly.

    Raises
    ------
    flowup.io.ArtifactError
        If the file is missing, damaged, or neither a summary nor a full Stokes artifact.
    """
    art = read_artifact(path)
    a = art.attrs
    if not a.get("summary", False):
        return summarize(_full_result(art), attrs=dict(a))
    need = ("converged", "residual", "iterations", "axis", "viscosity", "shape")
    missing = [k for k in need if k not in a]
    if "voxel_size" not in a and "voxel_size" not in art.data:
        missing.append("voxel_size")
    names = ("velocity_mean", "pressure_mean", "pressure_profile", "flux_profile",
             "fluid_fraction")
    missing += [n for n in names if n not in art.data]
    if missing:
        raise ArtifactError(f"{art.path}: not a Stokes summary (missing {missing})")
    slices = {}
    for normal, name in enumerate(_AXES):
        g = f"slices/{name}"
        if f"{g}/speed" not in art.data:
            continue
        slices[normal] = FlowSlice(
            normal=normal, index=int(art.group_attrs.get(g, {}).get("index", -1)),
            fluid=np.asarray(art[f"{g}/fluid"], dtype=bool),
            speed=np.asarray(art[f"{g}/speed"], dtype=np.float64),
            pressure=np.asarray(art[f"{g}/pressure"], dtype=np.float64),
        )
    shape = [int(s) for s in np.ravel(a["shape"])]
    return StokesSummary(
        axis=int(a["axis"]), shape=(shape[0], shape[1], shape[2]),
        voxel_size=voxel_size_of(art), viscosity=float(a["viscosity"]),
        converged=bool(a["converged"]), residual=float(a["residual"]),
        iterations=int(a["iterations"]), fluid_fraction=float(art["fluid_fraction"]),
        velocity_mean=np.asarray(art["velocity_mean"], dtype=float),
        pressure_mean=float(art["pressure_mean"]),
        pressure_profile=np.asarray(art["pressure_profile"], dtype=float),
        flux_profile=np.asarray(art["flux_profile"], dtype=float),
        slices=slices, attrs=dict(a),
    )


def keep_fields(source: str | os.PathLike, target: str | os.PathLike) -> str:
    """Keep a full-field artifact under a second name: a hard link (no second copy on
    disk), or an atomic copy where the filesystem refuses links.

    Returns
    -------
    str
        ``"hard link"`` or ``"copy"``.

    Raises
    ------
    flowup.io.ArtifactError
        If ``source`` does not exist.
    """
    import shutil

    if not Path(source).is_file():
        raise ArtifactError(f"{source}: artifact does not exist")
    how = []

    def link_or_copy(tmp: Path) -> None:
        tmp.unlink(missing_ok=True)
        try:
            os.link(source, tmp)
            how.append("hard link")
        except OSError:
            shutil.copy2(source, tmp)
            how.append("copy")

    write_atomic(target, link_or_copy)
    return how[-1]


def _full_result(art) -> StokesResult:
    """The solve of a full-field artifact already read (solver diagnostics not needed by
    a summary default to NaN / empty)."""
    names = ["pressure", "fluid"] + [f"velocity/{n}" for n in _AXES]
    missing = [n for n in names if n not in art.data]
    missing += [k for k in ("axis",) if k not in art.attrs]
    if "voxel_size" not in art.attrs and "voxel_size" not in art.data:
        missing.append("voxel_size")
    if missing:
        raise ArtifactError(f"{art.path}: neither a Stokes summary nor a full Stokes "
                            f"artifact (missing {missing})")
    a = art.attrs
    return StokesResult(
        pressure=np.asarray(art["pressure"], dtype=np.float64),
        velocity=tuple(np.asarray(art[f"velocity/{n}"], dtype=np.float64)
                       for n in _AXES),  # type: ignore[arg-type]
        fluid=np.asarray(art["fluid"], dtype=bool), axis=int(a["axis"]),
        periodic=bool(a.get("periodic", False)), driving=float(a.get("driving", np.nan)),
        voxel_size=voxel_size_of(art), viscosity=float(a.get("viscosity", np.nan)),
        iterations=int(a.get("iterations", 0)), residual=float(a.get("residual", np.nan)),
        converged=bool(a.get("converged", False)), seconds=float(a.get("seconds", np.nan)),
        residual_history=np.atleast_1d(np.asarray(art.data.get("residual_history", []),
                                                  dtype=float)),
        method=str(a.get("method", "")), n_unknowns=int(a.get("n_unknowns", 0)),
    )
