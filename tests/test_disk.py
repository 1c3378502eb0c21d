"""The disk estimate of a run (flowup.disk): sphere counts, the artifact list of a config,
the sums, the transient peak and the message that stops a run."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from _wfutil import ROOT

from flowup import disk
from flowup.config import resolve_cases, viewable
from flowup.disk import Planned, SizeModel


@pytest.fixture
def cfg():
    return yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())


def test_expected_spheres_matches_sampling():
    dem = {"box_length": 4.0e-3, "rmin": 1.5e-4, "rmax": 3.0e-4, "radius_scale": 1.0,
           "initial_porosity": 0.45}
    rng = np.random.default_rng(0)
    r = dem["rmin"] * (dem["rmax"] / dem["rmin"]) ** rng.uniform(0, 1, 400_000)
    n_mc = (1 - 0.45) * 4.0e-3**3 / (4 / 3 * math.pi * (r**3).mean())
    assert disk.expected_spheres(dem) == pytest.approx(n_mc, rel=5e-3)
    # one radius: exact; halved volumes (case C) double the count
    mono = dict(dem, rmax=dem["rmin"])
    assert disk.expected_spheres(mono) == pytest.approx(
        0.55 * 4.0e-3**3 / (4 / 3 * math.pi * 1.5e-4**3), rel=1e-12)
    c = dict(dem, radius_scale=2 ** (-1 / 3))
    assert disk.expected_spheres(c) == pytest.approx(2 * disk.expected_spheres(dem), rel=1e-12)


def test_planned_artifacts_follow_the_config(cfg):
    cases = resolve_cases(cfg)
    planned = disk.planned_artifacts(cases, viewable(cfg))
    kinds = [p.kind for p in planned]
    n_solves = sum(len(cases[c]["flow"]["axes"]) * len(
        [p for p in planned if p.kind == "conductivity" and p.path.startswith(f"{c}/upscale/")])
        for c in cases)
    main_summaries = [p for p in planned if p.kind == "stokes_summary"
                      and "/richardson/" not in p.path and "/comparison/" not in p.path]
    assert len(main_summaries) == n_solves == 321  # the paper's 321 solves
    temp = [p for p in planned if p.transient]
    assert all(p.kind == "stokes_fields" and "/flow/tmp/" in p.path for p in temp)
    # + the Richardson fine solves of A/01 (96^3) and the comparison's hybge-flow3d ones
    # (its as-printed K at 96^3 is the Richardson chain's)
    assert len(temp) == n_solves + 3 + 3
    assert sorted(p.path for p in temp if "/comparison/" in p.path) == [
        f"A/comparison/hybge-flow3d/n96/flow/tmp/fields_01_{a}.h5" for a in "xyz"]
    assert not [p for p in planned if p.path.startswith("A/comparison/n96/")]
    kept = [p.path for p in planned if p.kind == "stokes_fields" and not p.transient]
    assert kept == [f"A/flow/fields_01_{a}.h5" for a in "xyz"]  # config/cases.yaml
    assert kinds.count("flow_viz") == 3  # quick profile: flow sidecars of the kept fields
    # the paper profile switches flow sidecars off
    cfg["profile"] = "paper"
    paper = disk.planned_artifacts(resolve_cases(cfg), viewable(cfg))
    assert not [p for p in paper if p.kind == "flow_viz"]
    # grid size enters as N^3 (1 + pad) per domain
    f = next(p for p in paper if p.kind == "stokes_fields")
    assert f.units == pytest.approx(200**3 * 1.05)


def test_estimate_sums_only_missing_and_peaks_transients():
    sizes = {"a": SizeModel("cell", 2.0, 10.0, "pore"), "b": SizeModel("file", 0.0, 5.0, "fit")}
    planned = [Planned("x/1", "a", 100), Planned("x/2", "a", 50), Planned("x/3", "b", 1),
               Planned("t/1", "a", 1000, True), Planned("t/2", "a", 10, True),
               Planned("t/3", "a", 500, True)]
    orig = dict(disk.SIZES)
    disk.SIZES.update(sizes)
    try:
        est = disk.estimate(planned, existing=["x/2"], concurrent_solves=2)
    finally:
        disk.SIZES.clear()
        disk.SIZES.update(orig)
    assert est.permanent == 210.0 + 5.0
    assert est.by_stage == {"pore": 210.0, "fit": 5.0}
    assert est.transient == 2010.0 + 1010.0  # the two largest temporary files
    assert est.required == est.permanent + est.transient
    assert est.n_artifacts == 5


def test_nothing_missing_needs_nothing(cfg):
    planned = disk.planned_artifacts(resolve_cases(cfg), viewable(cfg))
    est = disk.estimate(planned, existing=[p.path for p in planned])
    assert est.required == 0 and disk.check_free_space(est, 0) is None


def test_the_message_gives_estimate_free_space_and_keys(cfg):
    cfg["profile"] = "paper"
    est = disk.estimate(disk.planned_artifacts(resolve_cases(cfg), viewable(cfg)))
    assert disk.check_free_space(est, est.required + 1) is None
    msg = disk.check_free_space(est, 1.0e9, "results/")
    assert msg is not None
    assert disk.human(est.required) in msg and "results/ has 1.00 GB free" in msg
    for key in ("flow.keep_fields", "richardson.snapshots", "grid_n", "disk_check=False"):
        assert key in msg, key


def test_paper_run_projection_stays_under_8_gb(cfg):
    """The default config on the paper profile: permanent artifacts plus the transient
    peak, from the measured per-cell sizes (docs/artifacts.md, "Disk")."""
    cfg["profile"] = "paper"
    est = disk.estimate(disk.planned_artifacts(resolve_cases(cfg), viewable(cfg)))
    assert est.required < 8e9
    # and without the temporary fields (all kept) it would not
    cfg["cases"]["A"]["flow"] = {"keep_fields": "all"}
    for case in ("B1", "B2", "C", "D", "D.r"):
        cfg["cases"][case]["flow"] = {**cfg["cases"][case].get("flow", {}),
                                      "keep_fields": "all"}
    everything = disk.estimate(disk.planned_artifacts(resolve_cases(cfg), viewable(cfg)))
    assert everything.permanent > 8e9


def test_human():
    assert disk.human(0) == "0 B"
    assert disk.human(1234) == "1.23 kB"
    assert disk.human(8.0e9) == "8.00 GB"


def test_rate_interpolates_in_log_n_and_clamps():
    m = SizeModel("cell", ((48, 12.0), (96, 10.0), (200, 4.0)), 100.0)
    assert m.rate(48) == 12.0 and m.rate(96) == 10.0 and m.rate(200) == 4.0
    assert m.rate(int(48 * 2**0.5)) == pytest.approx(11.0, abs=0.05)  # half-way in log N
    assert m.rate(16) == 12.0 and m.rate(400) == 4.0 and m.rate(None) == 12.0
    assert m.bytes(1000, 96) == 100.0 + 10.0 * 1000
    assert SizeModel("file", 0.0, 5.0).bytes(1, 200) == 5.0
