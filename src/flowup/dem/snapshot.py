"""Snapshot artifacts of the DEM stage (``results/{case}/dem/snap_{snap}.h5``).

Datasets (units in the file):

``ids`` (1), ``positions`` (N,3) m, ``radii`` (N,) m, ``box_lo``/``box_hi`` (3,) m (inner
faces of the walls: the pore stage voxelizes this box), ``wall_positions`` (6,) m and
``wall_stress`` (6,) Pa in the order xlo, xhi, ylo, yhi, zlo, zhi (compressive positive),
``target_stress`` Pa, ``load_kpa`` kPa, ``porosity`` (overlap- and wall-corrected),
``porosity_nominal`` (``1 - sum V_p / V_box``), ``overlap_fraction`` (overlap volume / box),
``coordination_number``, ``kinetic_energy`` J, ``unbalanced_force_ratio``, ``steps`` (time
steps of this level), ``step`` (cumulative counter), ``level``.

Root attributes: ``branch`` (L/U), ``snap``, ``stage`` (hydrostatic | oedometric | removal),
``removal_set`` (0 for plain snapshots), ``liggghts_version``, ``equilibrium_criterion``,
plus provenance.

:func:`read_snapshot` is the one reader of these files: the pore and flow stages (rule-I
voxelization, the sub-voxel boundary) and ``flowup permeability SNAPSHOT.h5 --grid N`` use it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flowup.dem.deck import WALLS
from flowup.dem.geometry import coordination_number, solid_volume
from flowup.io import ArtifactError, read_artifact, write_artifact

REQUIRED = ("ids", "positions", "radii", "box_lo", "box_hi", "wall_positions", "wall_stress",
            "target_stress", "load_kpa", "porosity")


@dataclass(frozen=True)
class Snapshot:
    """One DEM state as stored in a snapshot artifact (arrays in SI units).

    ``attrs`` holds the root attributes (``branch``, ``snap``, ``stage``, ``removal_set``,
    ...). ``porosity`` is the stored overlap- and wall-corrected porosity when the state was
    read back; :func:`write_snapshot` always recomputes it from the spheres, so a state
    being built leaves it NaN.
    """

    ids: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    wall_positions: np.ndarray
    wall_stress: np.ndarray
    target_stress: float
    load_kpa: float
    kinetic_energy: float
    unbalanced_force_ratio: float
    steps: int
    step: int
    level: int
    attrs: Mapping[str, Any]
    porosity: float = float("nan")

    @property
    def box_lo(self) -> np.ndarray:
        return wall_box(self.wall_positions)[0]

    @property
    def box_hi(self) -> np.ndarray:
        return wall_box(self.wall_positions)[1]


def wall_box(wall_positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(box_lo, box_hi)`` of the six wall positions (xlo, xhi, ylo, yhi, zlo, zhi), m."""
    w = np.asarray(wall_positions)
    return w[0::2].copy(), w[1::2].copy()


def snapshot_datasets(snap: Snapshot) -> dict[str, tuple[Any, str]]:
    """Datasets (values, units) of a snapshot, with the derived geometry computed."""
    sv = solid_volume(snap.positions, snap.radii, snap.box_lo, snap.box_hi)
    return {
        "ids": (np.asarray(snap.ids, dtype=np.int64), "1"),
        "positions": (np.asarray(snap.positions, float), "m"),
        "radii": (np.asarray(snap.radii, float), "m"),
        "box_lo": (snap.box_lo, "m"),
        "box_hi": (snap.box_hi, "m"),
        "wall_positions": (np.asarray(snap.wall_positions, float), "m"),
        "wall_stress": (np.asarray(snap.wall_stress, float), "Pa"),
        "target_stress": (float(snap.target_stress), "Pa"),
        "load_kpa": (float(snap.load_kpa), "kPa"),
        "porosity": (sv.porosity, "1"),
        "porosity_nominal": (sv.nominal_porosity, "1"),
        "overlap_fraction": (sv.overlap_fraction, "1"),
        "solid_volume": (sv.union_volume, "m^3"),
        "coordination_number": (coordination_number(snap.positions, snap.radii), "1"),
        "kinetic_energy": (float(snap.kinetic_energy), "J"),
        "unbalanced_force_ratio": (float(snap.unbalanced_force_ratio), "1"),
        "steps": (int(snap.steps), "1"),
        "step": (int(snap.step), "1"),
        "level": (int(snap.level), "1"),
    }


def write_snapshot(path: str | os.PathLike, snap: Snapshot,
                   provenance_attrs: Mapping[str, Any] | None = None) -> None:
    """Write a snapshot artifact atomically (temp name, rename on success)."""
    attrs = {"wall_names": list(WALLS), **dict(snap.attrs)}
    attrs["wall_names"] = ",".join(WALLS)
    write_artifact(path, snapshot_datasets(snap), attrs=attrs, provenance_attrs=provenance_attrs)


def read_snapshot(path: str | os.PathLike) -> Snapshot:
    """Read a snapshot artifact.

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file, when it is damaged, lacks a dataset of :data:`REQUIRED`, or its
        spheres or box are malformed (positions not (n, 3), radii not (n,), walls not
        ``lo < hi`` per axis).
    """
    art = read_artifact(path)
    for name in REQUIRED:
        art[name]  # noqa: B018 - raises ArtifactError naming the file and the dataset
    d = art.data
    pos = np.asarray(d["positions"], dtype=float)
    rad = np.asarray(d["radii"], dtype=float)
    walls = np.asarray(d["wall_positions"], dtype=float).reshape(-1)
    if pos.ndim != 2 or pos.shape[1] != 3 or rad.shape != (pos.shape[0],):
        raise ArtifactError(
            f"{path}: positions {pos.shape} and radii {rad.shape} do not describe n spheres"
        )
    if walls.shape != (6,) or np.any(walls[1::2] <= walls[0::2]):
        raise ArtifactError(f"{path}: wall_positions {walls.tolist()} invalid (need "
                            "xlo < xhi, ylo < yhi, zlo < zhi)")
    return Snapshot(
        ids=np.asarray(d["ids"]),
        positions=pos,
        radii=rad,
        wall_positions=walls,
        wall_stress=np.asarray(d["wall_stress"]),
        target_stress=float(d["target_stress"]),
        load_kpa=float(d["load_kpa"]),
        kinetic_energy=float(d.get("kinetic_energy", 0.0)),
        unbalanced_force_ratio=float(d.get("unbalanced_force_ratio", 0.0)),
        steps=int(d.get("steps", 0)),
        step=int(d.get("step", 0)),
        level=int(d.get("level", 0)),
        attrs=dict(art.attrs),
        porosity=float(d["porosity"]),
    )
