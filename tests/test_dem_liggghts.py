"""Integration tests of the DEM stage with the real LIGGGHTS binary (tiny packings)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_dem import DEM

from flowup.dem import liggghts as lg
from flowup.dem import stage
from flowup.dem.snapshot import read_snapshot

pytestmark = [
    pytest.mark.integration,
    pytest.mark.needs_binary("liggghts"),
]

ROOT = Path(__file__).resolve().parents[1]
TINY = dict(DEM, box_length=2.4e-3, equilibration_steps=1000, free_steps=1000)


def test_broken_deck_fails_with_liggghts_error_line(tmp_path):
    with pytest.raises(lg.LiggghtsError, match=r"ERROR.*[Uu]nknown command"):
        lg.run_deck("units si\nthis_is_not_a_command 1 2 3\nprint \"FLOWUP_DONE\"\n", tmp_path)


def test_failed_preparation_writes_no_outputs(tmp_path, monkeypatch):
    stage.write_packing(tmp_path / "packing.data", TINY)
    real = stage.dk.render_deck
    monkeypatch.setattr(stage.dk, "render_deck",
                        lambda t, p: real(t, p).replace("pair_coeff      * *", "pair_coeff * * 7"))
    with pytest.raises(lg.LiggghtsError, match="ERROR"):
        stage.prepare(tmp_path / "packing.data", TINY, tmp_path / "level_00.restart",
                      tmp_path / "snap_00.h5", tmp_path / "liggghts_00.log")
    assert not (tmp_path / "level_00.restart").exists()
    assert not (tmp_path / "snap_00.h5").exists()
    assert (tmp_path / "liggghts_00.log.failed").exists()
    assert not list(tmp_path.glob(".work_*"))


def _level_chain(d: Path, dem: dict) -> Path:
    """Packing, hydrostatic preparation and the levels 100 (L), 300 (L), 100 kPa (U)."""
    stage.write_packing(d / "packing.data", dem)
    stage.prepare(d / "packing.data", dem, d / "level_00.restart", d / "snap_00.h5",
                  d / "liggghts_00.log", d / "deck_00.in")
    for k, (load, br) in enumerate([(100, "L"), (300, "L"), (100, "U")], 1):
        info = {"snap": f"{k:02d}", "level": k, "load_kpa": load, "branch": br}
        stage.run_level(d / f"level_{k - 1:02d}.restart", d / f"snap_{k - 1:02d}.h5", dem, info,
                        d / f"level_{k:02d}.restart", d / f"snap_{k:02d}.h5",
                        d / f"liggghts_{k:02d}.log", d / f"deck_{k:02d}.in")
    return d


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    return _level_chain(tmp_path_factory.mktemp("chain"), TINY)


def test_chain_meets_stress_targets_with_fixed_lateral_walls(chain):
    snaps = [read_snapshot(chain / f"snap_{k:02d}.h5") for k in range(4)]
    np.testing.assert_allclose(snaps[0].wall_stress, 5e4, rtol=0.005)
    for s in snaps[1:]:
        assert abs(s.wall_stress[5] / s.target_stress - 1) <= 0.005
        np.testing.assert_array_equal(s.wall_positions[:4], snaps[1].wall_positions[:4])
        assert s.attrs["liggghts_version"].startswith("LIGGGHTS")
    # the count of spheres the walls lost is recorded and agrees with the positions
    for s in snaps:
        lost = ((s.positions < s.box_lo) | (s.positions > s.box_hi)).any(axis=1).sum()
        assert int(s.attrs["spheres_outside_walls"]) == lost
    eta = [float(stage.read_artifact(chain / f"snap_{k:02d}.h5")["porosity"]) for k in range(4)]
    assert eta[2] < eta[1]  # compaction on loading
    assert eta[3] < eta[1]  # unloading branch below loading
    assert (chain / "liggghts_03.log").read_text().strip().endswith("FLOWUP_DONE")
    assert len(snaps[0].radii) < 300


@pytest.fixture(scope="module")
def friction_chain(tmp_path_factory):
    """The same chain with frictional walls (case D: wall_friction 0.5)."""
    return _level_chain(tmp_path_factory.mktemp("friction"), dict(TINY, wall_friction=0.5))


def _bottom_over_top(snap) -> float:
    return float(snap.wall_stress[4] / snap.wall_stress[5])


def test_frictional_walls_carry_part_of_the_load(chain, friction_chain):
    """wall_friction = 0.5: the servo holds the top wall at its target (0.5 %), the lateral
    walls stay put and the packing compacts, as without friction; but the lateral walls
    now carry shear (Janssen), so the bottom wall sees less than the top on loading and
    more on unloading (the shear reverses).

    Measured (2026-12-15, 160 spheres): bottom/top = 0.605 (100 kPa L), 0.573 (300 L),
    1.297 (100 U); frictionless 0.9999-1.0001 at every level (the grains' weight, ~35 Pa,
    is < 4e-4 of 100 kPa). Porosity 0.4434 -> 0.4390 -> 0.4410. Bounds: bottom/top < 0.8
    loading and > 1.1 unloading (a Janssen estimate exp(-4 mu_w k H/D) with the measured
    lateral ratio k ~ 0.5 and H/D ~ 1 gives ~0.4: the sign and size, not the value);
    frictionless within 2e-3 of 1."""
    snaps = [read_snapshot(friction_chain / f"snap_{k:02d}.h5") for k in range(4)]
    np.testing.assert_allclose(snaps[0].wall_stress, 5e4, rtol=0.005)
    for s in snaps[1:]:
        assert abs(s.wall_stress[5] / s.target_stress - 1) <= 0.005
        np.testing.assert_array_equal(s.wall_positions[:4], snaps[1].wall_positions[:4])
        assert s.attrs["stage"] == "oedometric"
    ratio = [_bottom_over_top(s) for s in snaps[1:]]
    assert ratio[0] < 0.8 and ratio[1] < 0.8, ratio
    assert ratio[2] > 1.1, ratio
    eta = [float(stage.read_artifact(friction_chain / f"snap_{k:02d}.h5")["porosity"])
           for k in range(4)]
    assert eta[2] < eta[1]  # compaction on loading
    assert eta[3] < eta[1]  # unloading branch below loading
    for k in range(1, 4):
        plain = read_snapshot(chain / f"snap_{k:02d}.h5")
        assert _bottom_over_top(plain) == pytest.approx(1.0, abs=2e-3)


def test_level_logs_progress_while_running(chain, tmp_path, caplog):
    """The job log shows the level, steps and top-wall stress against the target as the
    equilibrium loop advances (streamed from LIGGGHTS's output, not written at the end)."""
    info = {"snap": "02", "level": 2, "load_kpa": 300, "branch": "L"}
    seen_during_run: list[bool] = []
    real = lg.run_deck

    def spy(*a, **kw):
        inner = kw["progress"]

        def progress(line):
            inner(line)
            seen_during_run.append(bool(caplog.records))
        return real(*a, **{**kw, "progress": progress})

    with caplog.at_level("INFO", logger="flowup.dem"):
        import unittest.mock as um
        with um.patch.object(stage.lg, "run_deck", spy):
            stage.run_level(chain / "level_01.restart", chain / "snap_01.h5", TINY, info,
                            tmp_path / "l.restart", tmp_path / "s.h5", tmp_path / "l.log",
                            case="T")
    msgs = [r.getMessage() for r in caplog.records]
    chunks = [m for m in msgs if "FLOWUP_SERVO" in m or "FLOWUP_HOLD" in m]
    assert chunks, msgs
    assert all(m.startswith("T level 02 (300 kPa, L): ") for m in chunks)
    assert any("top-wall stress" in m and "target 3e+05 Pa" in m and "| step " in m
               for m in chunks)
    assert any("FLOWUP_EQUILIBRIUM" in m for m in msgs)
    # records arrived before LIGGGHTS finished (the last lines are the state and DONE)
    assert any(seen_during_run[:-5])


def _level_in_subprocess(chain: Path, tmp_path: Path, info: dict) -> subprocess.Popen:
    """``stage.run_level`` of ``info`` in its own process group (as a Snakemake job)."""
    code = (
        "import sys, json; from pathlib import Path; from flowup.dem import stage\n"
        "a = json.loads(sys.argv[1]); c, t = Path(a['chain']), Path(a['out'])\n"
        "stage.run_level(c / 'level_01.restart', c / 'snap_01.h5', a['dem'], a['info'],\n"
        "                t / 'level_02.restart', t / 'snap_02.h5', t / 'liggghts_02.log')\n"
    )
    arg = json.dumps({"chain": str(chain), "out": str(tmp_path), "dem": TINY, "info": info})
    return subprocess.Popen([sys.executable, "-c", code, arg], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def test_resume_after_interrupted_level(chain, tmp_path):
    """A level killed (kill -9 of the job's process group) while LIGGGHTS is in its servo
    loop leaves no outputs; rerunning it from the previous level's restart file gives the
    same state as the uninterrupted chain. The kill follows the first servo line of the
    running log, not a clock."""
    info = {"snap": "02", "level": 2, "load_kpa": 300, "branch": "L"}
    outs = (tmp_path / "level_02.restart", tmp_path / "snap_02.h5", tmp_path / "liggghts_02.log")
    proc = _level_in_subprocess(chain, tmp_path, info)
    try:
        while proc.poll() is None:
            logs = list(tmp_path.glob(".work_02.*/liggghts.log"))
            if logs and "FLOWUP_SERVO" in logs[0].read_text(errors="replace"):
                break
            time.sleep(0.01)
        assert proc.poll() is None, f"the level ended before the kill: {proc.stderr.read()}"
        text = logs[0].read_text(errors="replace")
        assert "FLOWUP_DONE" not in text
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not any(p.exists() for p in outs)
    stage.run_level(chain / "level_01.restart", chain / "snap_01.h5", TINY, info, *outs)
    again = read_snapshot(outs[1])
    ref = read_snapshot(chain / "snap_02.h5")
    np.testing.assert_allclose(again.positions, ref.positions, rtol=0, atol=1e-12)
    assert again.steps == ref.steps


def test_removal_on_a_real_snapshot(chain, tmp_path):
    first = stage.read_artifact(chain / "snap_01.h5")
    eta0 = float(first["porosity"])
    rem = {"porosity_targets": [eta0 + 0.01, eta0 + 0.04], "seed": 11}
    sets = stage.write_removal_sets(tmp_path / "sets.h5",
                                    [chain / "snap_01.h5", chain / "snap_02.h5"], rem)
    assert set(sets[0]) < set(sets[1])
    for lvl in ("01", "02"):
        for k in (1, 2):
            out = tmp_path / f"snap_{lvl}r{k}.h5"
            stage.remove_spheres(tmp_path / "sets.h5", chain / f"snap_{lvl}.h5", k, out)
            art = stage.read_artifact(out)
            assert art.attrs["removal_set"] == k
            assert not np.isin(art["ids"], sets[k - 1]).any()
    eta11 = float(stage.read_artifact(tmp_path / "snap_01r1.h5")["porosity"])
    assert eta0 + 0.01 <= eta11 < eta0 + 0.02


@pytest.mark.needs_binary("mpirun")
def test_two_ranks_agree_with_one_rank(chain, tmp_path):
    """MPI decomposition (mpirun -np 2) reproduces a one-rank load level to 4 digits in
    porosity. (A whole preparation is chaotic: summation order differs between
    decompositions and the frictionless servo compaction amplifies it to ~1e-3; see
    docs/dem.md.)"""
    info = {"snap": "02", "level": 2, "load_kpa": 300, "branch": "L"}
    eta = []
    for ranks in (1, 2):
        d = tmp_path / f"r{ranks}"
        stage.run_level(chain / "level_01.restart", chain / "snap_01.h5", TINY, info,
                        d / "l.restart", d / "s.h5", d / "l.log", ranks=ranks)
        eta.append(float(stage.read_artifact(d / "s.h5")["porosity"]))
    assert abs(eta[0] - eta[1]) < 1e-4


def _tiny_config(path: Path, loads: list[int]) -> None:
    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    cfg["profiles"]["tiny"] = {"box_length": TINY["box_length"], "grid_n": 16}
    cfg["profile"] = "tiny"
    cfg["defaults"]["dem"].update(loads_kpa=loads, equilibration_steps=1000, free_steps=1000)
    cfg["cases"] = {"T": {}}
    path.write_text(yaml.safe_dump(cfg))


def _snakemake(workdir: Path, *args: str) -> str:
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(workdir), "--configfile", str(workdir / "cases.yaml"),
           "--cores", "1", *args]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout + out.stderr


def test_snakemake_chain_resumes_and_reruns_only_changed_levels(tmp_path):
    _tiny_config(tmp_path / "cases.yaml", [100, 200, 100])
    _snakemake(tmp_path, "results/T/dem/snap_02.h5")
    dem = tmp_path / "results" / "T" / "dem"
    assert (dem / "liggghts_02.log").exists() and (dem / "deck_02.in").exists()
    # interrupted level 02: its outputs are gone; only level 02 is to be redone
    for name in ("snap_02.h5", "level_02.restart", "liggghts_02.log", "deck_02.in"):
        (dem / name).unlink()
    dry = _snakemake(tmp_path, "-n", "results/T/dem/snap_02.h5")
    assert "dem_level" in dry and "dem_prepare" not in dry and "dem_packing" not in dry
    assert "level=02" in dry and "level=01" not in dry
    _snakemake(tmp_path, "results/T/dem/snap_02.h5")
    # editing the second load reruns level 02 only (levels 00-01 stay cached)
    _tiny_config(tmp_path / "cases.yaml", [100, 250, 100])
    dry = _snakemake(tmp_path, "-n", "results/T/dem/snap_03.h5")
    assert "level=01" not in dry and "level=02" in dry and "level=03" in dry
    assert "dem_prepare" not in dry
