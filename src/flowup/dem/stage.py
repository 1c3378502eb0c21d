"""DEM stage orchestration (the I/O edge): packing file, preparation, load levels, removal.

Each function runs one cached workflow target: it renders the deck, runs LIGGGHTS in a
private work directory beside the outputs, checks the result (exit code, ERROR line,
completion marker, measured stress within tolerance, lateral walls at rest) and only then
moves the restart, snapshot, deck and LIGGGHTS log to their final names. On failure the
LIGGGHTS log is kept as ``<log>.failed`` and nothing is written under a final name.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from flowup import __version__
from flowup.dem import deck as dk
from flowup.dem import liggghts as lg
from flowup.dem.packing import Packing, generate_packing
from flowup.dem.removal import nested_removal_sets
from flowup.dem.snapshot import Snapshot, read_snapshot, wall_box, write_snapshot
from flowup.io import provenance, read_artifact, write_artifact, write_atomic

log = logging.getLogger("flowup.dem")

EQUILIBRIUM_CRITERION = (
    "paper loop: servo phase until |sigma - target| < tol/3, then walls held for "
    "equilibration_steps and cycled until the unbalanced-force ratio mean|F_i|/(sigma <pi r^2>) "
    "< ufr_tolerance; the stress is measured and the loop repeats if |sigma - target| > tol"
)


class DemError(RuntimeError):
    """A DEM target cannot be produced (LIGGGHTS failed or the result violates a check)."""


@dataclass(frozen=True)
class LevelResult:
    """What one LIGGGHTS target produced.

    Attributes
    ----------
    snapshot : Snapshot
    wall_time : float
        Wall-clock seconds of the LIGGGHTS process(es).
    reservo : int
        How often the paper loop had to servo again after a hold phase.
    """

    snapshot: Snapshot
    wall_time: float
    reservo: int


# thermo column names as LIGGGHTS prints them (it drops the v_/c_ prefixes of the deck)
WALL_STRESS_COLUMNS = ("sxlo", "sxhi", "sylo", "syhi", "szlo", "szhi")


class ProgressLog:
    """Turn LIGGGHTS output lines into progress records while a deck runs.

    Keeps the latest thermo row and, at each marker of the equilibrium loop
    (``FLOWUP_SERVO`` / ``FLOWUP_HOLD`` chunks, at most one per ``min_interval`` seconds;
    ``FLOWUP_RELAXED``, ``FLOWUP_RESERVO``, ``FLOWUP_EQUILIBRIUM`` always), emits one line:
    phase, step, top-wall stress against the target, the mean lateral stress and the
    unbalanced-force ratio.

    Parameters
    ----------
    label : str
        Prefix of every record (``"level 05 (500 kPa)"``).
    target_stress : float
        Servo target, Pa.
    emit : callable
        Receives each record (``logging.Logger.info``).
    min_interval : float
        Seconds between two chunk records.
    clock : callable
        Monotonic clock, s (injectable for tests).
    """

    def __init__(self, label: str, target_stress: float, emit: Callable[[str], Any],
                 min_interval: float = 2.0, clock: Callable[[], float] = time.monotonic):
        self.label, self.target, self.emit = label, float(target_stress), emit
        self.min_interval, self.clock = float(min_interval), clock
        self.columns: tuple[str, ...] = ()
        self.row: dict[str, float] = {}
        self.last_emit = -np.inf

    def __call__(self, line: str) -> None:
        parts = line.split()
        if not parts:
            return
        if parts[0] == "Step":
            self.columns = tuple(c.removeprefix("v_").removeprefix("c_") for c in parts)
            return
        if self.columns and len(parts) == len(self.columns):
            try:
                self.row = dict(zip(self.columns, map(float, parts), strict=True))
                return
            except ValueError:
                pass
        marker = parts[0]
        if not marker.startswith("FLOWUP_") or marker in ("FLOWUP_STATE", "FLOWUP_DONE"):
            return
        chunk = marker in ("FLOWUP_SERVO", "FLOWUP_HOLD")
        now = self.clock()
        if chunk and now - self.last_emit < self.min_interval:
            return
        self.last_emit = now
        self.emit(f"{self.label}: {' '.join(parts)}{self._state()}")

    def _state(self) -> str:
        r = self.row
        if "Step" not in r:
            return ""
        out = f" | step {int(r['Step'])}"
        if all(c in r for c in WALL_STRESS_COLUMNS):
            top = r["szhi"]
            lateral = np.mean([r[c] for c in WALL_STRESS_COLUMNS[:4]])
            out += (f", top-wall stress {top:.5g} Pa (target {self.target:.5g} Pa, "
                    f"{top / self.target - 1.0:+.2%}), lateral mean {lateral:.5g} Pa")
        if "ufr" in r:
            out += f", ufr {r['ufr']:.3g}"
        return out


def make_packing(dem: Mapping[str, Any]) -> Packing:
    """Generate the initial packing of a resolved ``dem`` section (pure)."""
    return generate_packing(dem["box_length"], dem["rmin"], dem["rmax"],
                            dem["initial_porosity"], dem["seed"], dem["radius_scale"])


def write_packing(path: str | os.PathLike, dem: Mapping[str, Any]) -> Packing:
    """Write the LIGGGHTS data file of the case's packing (atomically); return the packing."""
    pk = make_packing(dem)
    text = dk.data_file(pk.positions, pk.radii, dem["density"], pk.box_lo, pk.box_hi)
    write_atomic(path, lambda tmp: tmp.write_text(text))
    return pk


def read_data_file(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ids, positions, radii) of a LIGGGHTS data file written by :func:`write_packing`."""
    lines = Path(path).read_text().splitlines()
    i = lines.index("Atoms")
    arr = np.loadtxt(lines[i + 2 :], ndmin=2)
    return arr[:, 0].astype(np.int64), arr[:, 4:7], arr[:, 2] / 2.0


def _workdir(out: Path, tag: str) -> Path:
    wd = out.parent / f".work_{tag}.{os.getpid()}"
    shutil.rmtree(wd, ignore_errors=True)
    return wd


def _run(template: str, params: dk.DeckParams, files: Mapping[str, Any], restart_out: Path,
         liggghts_log: Path, deck_out: Path | None, ranks: int, tag: str,
         timeout: float | None, progress: ProgressLog | None = None,
         launcher: str | None = None) -> tuple[str, lg.FinalState, lg.Dump, float, Path]:
    deck_text = dk.render_deck(template, params)
    wd = _workdir(restart_out, tag)
    try:
        res = lg.run_deck(deck_text, wd, files, ranks=ranks, timeout=timeout, progress=progress,
                         launcher=launcher)
    except lg.LiggghtsError:
        failed = Path(f"{liggghts_log}.failed")
        if (wd / "liggghts.log").exists():
            shutil.copyfile(wd / "liggghts.log", failed)
        shutil.rmtree(wd, ignore_errors=True)
        raise
    text = res.log_path.read_text(errors="replace")
    state = lg.parse_state(text)
    dump = lg.read_dump(wd / "out.dump")
    return text, state, dump, res.wall_time, wd


def _commit(wd: Path, restart_out: Path, liggghts_log: Path, deck_out: Path | None) -> None:
    """Move restart, log and deck from the work dir to their final names; drop the work dir."""
    if deck_out is not None:
        os.replace(wd / "deck.in", deck_out)
    os.replace(wd / "liggghts.log", liggghts_log)
    os.replace(wd / "out.restart", restart_out)
    shutil.rmtree(wd, ignore_errors=True)


def _fail(wd: Path, liggghts_log: Path, message: str) -> DemError:
    if (wd / "liggghts.log").exists():
        shutil.copyfile(wd / "liggghts.log", f"{liggghts_log}.failed")
    shutil.rmtree(wd, ignore_errors=True)
    return DemError(message)


def prepare(data_path: str | os.PathLike, dem: Mapping[str, Any], restart_out: str | os.PathLike,
            snapshot_out: str | os.PathLike, liggghts_log: str | os.PathLike,
            deck_out: str | os.PathLike | None = None, ranks: int = 1, case: str = "",
            wildcards: Mapping[str, Any] | None = None,
            timeout: float | None = None, launcher: str | None = None) -> LevelResult:
    """Relax the packing and servo it to the hydrostatic stress sigma0 (level 00).

    Parameters
    ----------
    data_path : path
        LIGGGHTS data file of the packing.
    dem : mapping
        Resolved ``dem`` section.
    restart_out, snapshot_out, liggghts_log, deck_out : path
        Outputs: LIGGGHTS restart, snapshot artifact, LIGGGHTS log, rendered deck.
    ranks : int
        MPI ranks.
    case : str
        Case name (provenance, deck header).
    wildcards : mapping, optional
        Snakemake wildcards (provenance).
    timeout : float, optional
        Seconds before LIGGGHTS is killed.
    launcher : str, optional
        MPI launcher for ``ranks > 1`` (:func:`flowup.dem.liggghts.command`): ``"mpirun"``
        by default, ``"srun"`` inside a SLURM job.
    """
    restart_out, liggghts_log = Path(restart_out), Path(liggghts_log)
    deck_out = Path(deck_out) if deck_out else None
    ids, pos, rad = read_data_file(data_path)
    lo, hi = np.zeros(3), np.full(3, float(dem["box_length"]))
    sigma = float(dem["sigma0_kpa"]) * 1e3
    params = dk.deck_params(dem, "prepare", sigma, lo, hi, float(np.mean(np.pi * rad**2)),
                            case, __version__, 0)
    files = {"packing.data": Path(data_path), **dk.wall_plates(lo, hi)}
    progress = ProgressLog(f"{case} level 00 (hydrostatic {sigma:.6g} Pa)", sigma, log.info)
    log.info("%s level 00: %d spheres, hydrostatic target %.6g Pa, %d rank(s)", case, len(ids),
             sigma, ranks)
    text, state, dump, wall, wd = _run("prepare.in.j2", params, files, restart_out,
                                       liggghts_log, deck_out, ranks, "00", timeout, progress,
                                       launcher)
    tol = float(dem["stress_tolerance"])
    rel = np.abs(state.wall_stress / sigma - 1.0)
    if np.any(rel > tol):
        raise _fail(wd, liggghts_log, f"level 00: wall stresses {state.wall_stress} Pa not within "
                    f"+-{tol:.3%} of {sigma} Pa")
    snap = Snapshot(
        ids=dump.ids, positions=dump.positions, radii=dump.radii,
        wall_positions=state.wall_position, wall_stress=state.wall_stress,
        target_stress=sigma, load_kpa=float(dem["sigma0_kpa"]),
        kinetic_energy=state.kinetic_energy, unbalanced_force_ratio=state.ufr,
        steps=state.step, step=state.step, level=0,
        attrs=_attrs(text, "00", 0, "L", "hydrostatic", dem,
                     _outside(dump.positions, state.wall_position, case, 0)),
    )
    write_snapshot(snapshot_out, snap, provenance(case, wildcards, dem))
    _commit(wd, restart_out, liggghts_log, deck_out)
    return LevelResult(snap, wall, lg.count_markers(text, "FLOWUP_RESERVO"))


def _attrs(text: str, snap: str, level: int, branch: str, stage: str,
           dem: Mapping[str, Any], outside: int) -> dict[str, Any]:
    dt, t_r = dk.timestep_of(dem)
    return {
        "spheres_outside_walls": outside,
        "snap": snap, "level": level, "branch": branch, "stage": stage, "removal_set": 0,
        "liggghts_version": lg.liggghts_version(text),
        "equilibrium_criterion": EQUILIBRIUM_CRITERION,
        "timestep": dt, "rayleigh_time": t_r,
        "reservo_count": lg.count_markers(text, "FLOWUP_RESERVO"),
        "timestep_warnings": sum(1 for ln in text.splitlines() if "rayleigh time" in ln),
    }


def _outside(positions: np.ndarray, wall_position: np.ndarray, case: str, level: int) -> int:
    """Count (and log) the spheres the walls have lost; they stay in the snapshot (ids are
    kept), and the pore stage's box excludes them."""
    from flowup.dem.geometry import spheres_outside

    n = spheres_outside(positions, *wall_box(wall_position))
    if n:
        log.warning("%s level %02d: %d sphere(s) outside the walls (lost through a wall; "
                    "docs/dem.md, 'Spheres outside the walls')", case, level, n)
    return n


def run_level(prev_restart: str | os.PathLike, prev_snapshot: str | os.PathLike,
              dem: Mapping[str, Any], info: Mapping[str, Any], restart_out: str | os.PathLike,
              snapshot_out: str | os.PathLike, liggghts_log: str | os.PathLike,
              deck_out: str | os.PathLike | None = None, ranks: int = 1, case: str = "",
              wildcards: Mapping[str, Any] | None = None,
              timeout: float | None = None, launcher: str | None = None) -> LevelResult:
    """One oedometric load level, continued from the previous level's restart file.

    Parameters
    ----------
    prev_restart, prev_snapshot : path
        Restart file and snapshot of the level before (its box gives the wall planes).
    dem : mapping
        Resolved ``dem`` section.
    info : mapping
        ``{"snap", "level", "load_kpa", "branch"}`` of this level.
    restart_out, snapshot_out, liggghts_log, deck_out : path
        Outputs.
    ranks, case, wildcards, timeout, launcher
        As in :func:`prepare`.
    """
    restart_out, liggghts_log = Path(restart_out), Path(liggghts_log)
    deck_out = Path(deck_out) if deck_out else None
    prev = read_snapshot(prev_snapshot)
    lo, hi = prev.box_lo, prev.box_hi
    sigma = float(info["load_kpa"]) * 1e3
    level = int(info["level"])
    params = dk.deck_params(dem, "level", sigma, lo, hi, float(np.mean(np.pi * prev.radii**2)),
                            case, __version__, level)
    files = {"in.restart": Path(prev_restart), **dk.wall_plates(lo, hi)}
    progress = ProgressLog(f"{case} level {level:02d} ({info['load_kpa']} kPa, "
                           f"{info['branch']})", sigma, log.info)
    log.info("%s level %02d: from step %d, top-wall target %.6g Pa, %d rank(s)", case, level,
             prev.step, sigma, ranks)
    text, state, dump, wall, wd = _run("level.in.j2", params, files, restart_out, liggghts_log,
                                       deck_out, ranks, f"{level:02d}", timeout, progress,
                                       launcher)
    tol = float(dem["stress_tolerance"])
    rel = abs(state.wall_stress[5] / sigma - 1.0)
    if rel > tol:
        raise _fail(wd, liggghts_log, f"level {level:02d}: top-wall stress "
                    f"{state.wall_stress[5]:.6g} Pa is {rel:.3%} off {sigma} Pa (tol {tol:.3%})")
    moved = np.abs(state.wall_position[:4] - prev.wall_positions[:4])
    if np.any(moved > 1e-9 * float(dem["box_length"])):
        raise _fail(wd, liggghts_log, f"level {level:02d}: lateral walls moved by {moved} m")
    snap = Snapshot(
        ids=dump.ids, positions=dump.positions, radii=dump.radii,
        wall_positions=state.wall_position, wall_stress=state.wall_stress,
        target_stress=sigma, load_kpa=float(info["load_kpa"]),
        kinetic_energy=state.kinetic_energy, unbalanced_force_ratio=state.ufr,
        steps=state.step - prev.step, step=state.step, level=level,
        attrs=_attrs(text, str(info["snap"]), level, str(info["branch"]), "oedometric", dem,
                     _outside(dump.positions, state.wall_position, case, level)),
    )
    write_snapshot(snapshot_out, snap, provenance(case, wildcards, dem))
    _commit(wd, restart_out, liggghts_log, deck_out)
    return LevelResult(snap, wall, lg.count_markers(text, "FLOWUP_RESERVO"))


def write_removal_sets(path: str | os.PathLike, parent_snapshots: list[str | os.PathLike],
                       removal: Mapping[str, Any], case: str = "",
                       wildcards: Mapping[str, Any] | None = None) -> list[np.ndarray]:
    """Nested removal sets sized on the first parent snapshot; write them as an artifact.

    Datasets ``set_1 .. set_S`` (sphere ids), ``porosity_target``, the achieved
    ``porosity_first`` (porosity of the first snapshot with each set removed) and
    ``porosity_parent``. With ``removal["relative_to"]`` set, the targets are read as
    stated for a parent of that porosity and shifted by ``porosity_parent - relative_to``
    (the increments are kept). A target at or below the parent porosity gives an empty set
    (logged, and listed in the ``warnings`` attribute).
    """
    first = read_snapshot(parent_snapshots[0])
    eta_first = _removed(first, np.empty(0, dtype=np.int64)).attrs["__porosity"]
    targets = [float(t) for t in removal["porosity_targets"]]
    ref = removal.get("relative_to")
    if ref is not None:
        # targets were stated for a parent of porosity `relative_to`: keep the increments
        targets = [t - float(ref) + eta_first for t in targets]
    sets = nested_removal_sets(first.ids, first.positions, first.radii, first.box_lo,
                               first.box_hi, targets, int(removal["seed"]))
    achieved = [_removed(first, s).attrs["__porosity"] for s in sets]
    warnings = [f"set {k + 1}: target {t:.5f} <= parent porosity {eta_first:.5f}; empty set"
                for k, t in enumerate(targets) if t <= eta_first]
    for w in warnings:
        log.warning(w)
    data: dict[str, tuple[Any, str]] = {f"set_{k + 1}": (s, "1") for k, s in enumerate(sets)}
    data["porosity_target"] = (np.asarray(targets), "1")
    data["porosity_first"] = (np.asarray(achieved), "1")
    data["porosity_parent"] = (eta_first, "1")
    write_artifact(path, data, attrs={"n_sets": len(sets), "first_snapshot":
                                      str(parent_snapshots[0]), "warnings": warnings},
                   provenance_attrs=provenance(case, wildcards, removal))
    return sets


def _removed(snap: Snapshot, ids: np.ndarray) -> Snapshot:
    from flowup.dem.geometry import porosity

    keep = ~np.isin(snap.ids, ids)
    pos, rad = snap.positions[keep], snap.radii[keep]
    attrs = dict(snap.attrs)
    attrs["__porosity"] = porosity(pos, rad, snap.box_lo, snap.box_hi)
    return replace(snap, ids=snap.ids[keep], positions=pos, radii=rad, attrs=attrs,
                   porosity=attrs["__porosity"])


def remove_spheres(sets_path: str | os.PathLike, parent_snapshot: str | os.PathLike,
                   removal_set: int, out: str | os.PathLike, case: str = "",
                   wildcards: Mapping[str, Any] | None = None) -> Snapshot:
    """Parent snapshot with removal set ``removal_set`` (1-based) taken out."""
    sets = read_artifact(sets_path)
    ids = np.asarray(sets[f"set_{int(removal_set)}"])
    parent = read_snapshot(parent_snapshot)
    derived = _removed(parent, ids)
    attrs = {k: v for k, v in derived.attrs.items() if not k.startswith("__")
             and k not in ("created", "git_commit", "flowup_version", "case", "wildcards",
                           "config_hash")}
    level = int(parent.level)
    attrs.update(removal_set=int(removal_set), stage="removal", snap=f"{level:02d}r{removal_set}",
                 parent_snapshot=str(parent_snapshot), removed_count=int(ids.size))
    derived = replace(derived, attrs=attrs)
    write_snapshot(out, derived, provenance(case, wildcards, {"removal_set": int(removal_set),
                                                              "parent": str(parent_snapshot)}))
    return derived
