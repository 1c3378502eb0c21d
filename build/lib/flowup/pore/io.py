"""Artifacts of the pore stage: DEM snapshots in, rule-I grids and flow domains out.

The snapshots are read with the DEM stage's reader, :func:`flowup.dem.snapshot.read_snapshot`.

``results/{case}/pore/solid_{snap}.h5``
    ``solid`` (bool, rule-I grid), ``voxel_size`` [m] (3,) = ``(h_x, h_y, h_z)``,
    ``origin`` [m] (corner of cell 0),
    ``seam`` [1] and ``slip`` [m] per axis (:class:`flowup.pore.voxelize.VoxelGrid`: first
    cell of the upper part, its shift), ``box_lo``/``box_hi`` [m] (DEM box), ``porosity``
    [1] (rule-I grid), ``n_spheres``, ``mean_diameter`` [m] (of the spheres);
    root attrs ``load_kpa``, ``branch``, ``removal_set``, ``snapshot_porosity`` (the DEM's),
    ``grid_n``, ``grid_anchor``, ``spacing``, ``voxel_box`` (the grid rule).
``results/{case}/pore/fluid_{snap}_{axis}.h5``
    ``fluid`` (bool, trimmed + padded domain), ``voxel_size`` (3,) m, ``origin`` (corner of domain
    cell 0, m), ``porosity/<step>`` [1] for each of
    :data:`flowup.pore.geometry.POROSITY_STEPS` (plus ``cleanup_domain`` after a
    ``pore.cleanup``); root attrs ``axis`` (0/1/2), ``axis_name``,
    ``trim_cells``, ``pad_cells``, ``sample_shape``, ``dead_ends``, ``n_isolated_cells``,
    ``n_dead_end_cells``, ``cleanup``, ``n_cleanup_closed_cells``, ``n_dead_pore_cells``,
    ``grid_n``, plus the snapshot attrs.

Artifacts written before per-axis spacing store ``voxel_size`` as one number (cubes);
:func:`voxel_size_of` reads either form.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowup.dem.snapshot import Snapshot
from flowup.io import ArtifactError, read_artifact, write_artifact
from flowup.pore.geometry import AXIS_NAMES, POROSITY_STEPS, FluidDomain
from flowup.pore.voxelize import GRID_ANCHORS, SPACINGS, VoxelGrid, edges

SNAPSHOT_ATTRS = ("load_kpa", "branch", "removal_set")
VOXEL_BOX_RULES = {
    "walls": "isotropic h = max(box_hi - box_lo)/grid_n, walls on cell faces, seam at mid-edge",
    "centre": "isotropic h = max(box_hi - box_lo)/grid_n, centred on the box",
    "per-axis": "grid_n cells per edge, h_d = (box_hi - box_lo)_d / grid_n, walls on faces",
}


def voxel_size_of(art: Any) -> tuple[float, float, float]:
    """``(h_x, h_y, h_z)`` [m] of an artifact read with :func:`flowup.io.read_artifact`.

    Accepts the dataset or root attribute ``voxel_size`` as three numbers or as the one
    number of artifacts written before per-axis spacing (cubic cells).

    Raises
    ------
    flowup.io.ArtifactError
        If there is no ``voxel_size`` or it is neither one number nor three positive ones.
    """
    if "voxel_size" in art.data:
        value = art.data["voxel_size"]
    elif "voxel_size" in art.attrs:
        value = art.attrs["voxel_size"]
    else:
        raise ArtifactError(f"{art.path}: no 'voxel_size' (dataset or attribute)")
    try:
        return edges(value)
    except ValueError as exc:
        raise ArtifactError(f"{art.path}: 'voxel_size' {exc}") from None


def _plain(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """numpy scalars -> Python scalars (JSON-friendly)."""
    return {k: (v.item() if isinstance(v, np.generic) else v) for k, v in attrs.items()}


def write_solid(
    path: str | os.PathLike,
    solid: np.ndarray,
    grid: VoxelGrid,
    snapshot: Snapshot,
    grid_n: int,
    provenance_attrs: Mapping[str, Any] | None = None,
    anchor: str = "centre",
    spacing: str = "cubic",
) -> Path:
    """Write ``solid_{snap}.h5`` (rule-I grid of a snapshot).

    ``anchor`` and ``spacing`` are what ``grid`` was made with
    (:func:`flowup.pore.voxel_grid`), recorded as the attrs ``grid_anchor``, ``spacing``
    and ``voxel_box`` (the anchor does not apply to per-axis cells).
    """
    if anchor not in GRID_ANCHORS:
        raise ValueError(f"anchor must be one of {GRID_ANCHORS}, got {anchor!r}")
    if spacing not in SPACINGS:
        raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")
    por = 1.0 - float(np.count_nonzero(solid)) / solid.size
    # load_kpa is a dataset of the snapshot, branch and removal_set root attributes
    attrs: dict[str, Any] = {"load_kpa": float(snapshot.load_kpa)}
    attrs.update(_plain({k: snapshot.attrs[k] for k in SNAPSHOT_ATTRS[1:]
                         if k in snapshot.attrs}))
    attrs["snapshot_porosity"] = float(snapshot.porosity)
    attrs.update(grid_n=int(grid_n), grid_anchor=anchor, spacing=spacing,
                 voxel_box=VOXEL_BOX_RULES["per-axis" if spacing == "per-axis" else anchor],
                 rule="I (cell centre in a sphere)")
    return write_artifact(
        path,
        {
            "solid": (np.asarray(solid, dtype=bool), "bool"),
            "voxel_size": (np.asarray(grid.voxel_size, dtype=float), "m"),
            "origin": (np.asarray(grid.origin, dtype=float), "m"),
            "seam": (np.asarray(grid.seam, dtype=np.int64), "1"),
            "slip": (np.asarray(grid.slip, dtype=float), "m"),
            "box_lo": (snapshot.box_lo, "m"),
            "box_hi": (snapshot.box_hi, "m"),
            "porosity": (por, "1"),
            "n_spheres": (int(snapshot.radii.size), "1"),
            # for the voxels-per-diameter of messages and logs (pore.cleanup)
            "mean_diameter": (2.0 * float(np.mean(snapshot.radii)), "m"),
        },
        attrs=attrs,
        provenance_attrs=provenance_attrs,
    )


@dataclass(frozen=True)
class SolidGrid:
    """A rule-I grid read back: ``solid``, ``voxel_size`` (3,) [m], ``origin`` [m],
    ``attrs``."""

    solid: np.ndarray
    voxel_size: tuple[float, float, float]
    origin: np.ndarray
    porosity: float
    attrs: dict[str, Any]
    mean_diameter: float = float("nan")

    @property
    def voxels_per_diameter(self) -> float:
        """Mean sphere diameter over the longest voxel edge (NaN for grids written before
        it was stored)."""
        return self.mean_diameter / max(self.voxel_size)


def read_solid(path: str | os.PathLike) -> SolidGrid:
    """Read ``solid_{snap}.h5``."""
    art = read_artifact(path)
    solid = np.asarray(art["solid"]).astype(bool)
    if solid.ndim != 3:
        raise ArtifactError(f"{path}: 'solid' must be 3D, has shape {solid.shape}")
    return SolidGrid(
        solid=solid,
        voxel_size=voxel_size_of(art),
        origin=np.asarray(art.data.get("origin", np.zeros(3)), dtype=float),
        porosity=float(art.data.get("porosity", 1.0 - solid.mean())),
        attrs=_plain(art.attrs),
        mean_diameter=float(art.data.get("mean_diameter", float("nan"))),
    )


def write_fluid(
    path: str | os.PathLike,
    domain: FluidDomain,
    voxel_size: float | tuple[float, float, float],
    grid_origin: np.ndarray,
    attrs: Mapping[str, Any] | None = None,
    provenance_attrs: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``fluid_{snap}_{axis}.h5`` (flow domain of one direction).

    ``grid_origin`` is the corner of the rule-I grid; the stored ``origin`` is the corner
    of the domain (trim added on every axis, the pad subtracted along the flow axis).
    """
    h = np.asarray(edges(voxel_size))
    origin = np.asarray(grid_origin, dtype=float) + domain.trim_cells * h
    origin[domain.axis] -= domain.pad_cells * h[domain.axis]
    data: dict[str, tuple[Any, str]] = {
        "fluid": (domain.fluid, "bool"),
        "voxel_size": (h, "m"),
        "origin": (origin, "m"),
    }
    for step in POROSITY_STEPS:
        data[f"porosity/{step}"] = (float(domain.porosity[step]), "1")
    for step, value in domain.porosity.items():  # e.g. cleanup_domain (pore.cleanup)
        data.setdefault(f"porosity/{step}", (float(value), "1"))
    root = dict(attrs or {})
    root.update(
        axis=int(domain.axis),
        axis_name=AXIS_NAMES[domain.axis],
        trim_cells=int(domain.trim_cells),
        pad_cells=int(domain.pad_cells),
        sample_shape=[int(s) for s in domain.sample_shape],
        dead_ends=domain.dead_ends,
        n_isolated_cells=int(domain.n_isolated),
        n_dead_end_cells=int(domain.n_dead_end),
        cleanup=domain.cleanup,
        n_cleanup_closed_cells=int(domain.n_cleanup_closed),
        n_dead_pore_cells=int(domain.n_dead_pore),
    )
    return write_artifact(path, data, attrs=root, provenance_attrs=provenance_attrs)


@dataclass(frozen=True)
class FluidArtifact:
    """A flow domain read back (``fluid``, ``voxel_size`` (3,) [m], ``origin`` [m],
    metadata)."""

    fluid: np.ndarray
    voxel_size: tuple[float, float, float]
    origin: np.ndarray
    axis: int
    trim_cells: int
    pad_cells: int
    porosity: dict[str, float]
    attrs: dict[str, Any]


def read_fluid(path: str | os.PathLike) -> FluidArtifact:
    """Read ``fluid_{snap}_{axis}.h5``."""
    art = read_artifact(path)
    for key in ("axis", "trim_cells", "pad_cells"):
        if key not in art.attrs:
            raise ArtifactError(f"{path}: root attribute {key!r} missing (not a fluid domain?)")
    fluid = np.asarray(art["fluid"]).astype(bool)
    por = {
        s: float(art.data[f"porosity/{s}"]) for s in POROSITY_STEPS if f"porosity/{s}" in art.data
    }
    for k, v in art.data.items():  # steps beyond the standard ones (pore.cleanup)
        if k.startswith("porosity/"):
            por.setdefault(k.split("/", 1)[1], float(v))
    return FluidArtifact(
        fluid=fluid,
        voxel_size=voxel_size_of(art),
        origin=np.asarray(art["origin"], dtype=float),
        axis=int(art.attrs["axis"]),
        trim_cells=int(art.attrs["trim_cells"]),
        pad_cells=int(art.attrs["pad_cells"]),
        porosity=por,
        attrs=_plain(art.attrs),
    )


_MOVED = {"read_snapshot": "flowup.dem.snapshot.read_snapshot",
          "SphereSnapshot": "flowup.dem.snapshot.Snapshot"}


def __getattr__(name: str) -> Any:
    # deprecated names (flowup 0.1): the DEM stage owns the one snapshot reader and class
    if name in _MOVED:
        warnings.warn(
            f"flowup.pore.io.{name} is deprecated and will be removed; use {_MOVED[name]} "
            "(the DEM snapshot, with load_kpa and porosity as fields, not attrs)",
            FutureWarning, stacklevel=2)
        from flowup.dem import snapshot

        return getattr(snapshot, _MOVED[name].rsplit(".", 1)[1])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
