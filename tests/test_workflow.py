"""End-to-end: the real Snakemake workflow with the real liggghts binary on a tiny config.

One module-scoped run goes through every stage: DEM (case A: 100, 500, 1000, 500, 100 kPa;
A2: another seed, 100, 500, 100 kPa; ~200 spheres), pore, flow in x, y and z (32^3 grid),
upscale, the fit table and the Carman-Kozeny fits, Example 6.1 driven by each case's fit
(``biot.per_case``), and the report (summary.md with the paper's columns, figures). The
checks are physical (compaction, K falling with load, wall stress, the fit's exponent, the
Biot mass balance, the paper's values in the summary) and about the workflow (produced
files, `flowup inspect` on every artifact, a second run does nothing, editing one case
reruns only that case's jobs).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
import yaml
from _require import require_binary
from _wfutil import BIN, ROOT, SNAKEMAKE, copy_workflow, snakemake, tiny_config

from flowup.dem.snapshot import read_snapshot
from flowup.io import read_artifact

pytestmark = pytest.mark.integration  # the dry-run tests at the end need no liggghts


LOADS = (100, 500, 1000, 500, 100)
CONFIG = tiny_config({"A": {"richardson": {"snapshots": ["02"], "ratio": 1.5},
                            "flow": {"keep_fields": ["02"]}},
                      "A2": {"base": "A", "dem": {"seed": 2, "loads_kpa": [100, 500, 100]},
                             "richardson": {"snapshots": []}}},
                     loads=LOADS, axes=("x", "y", "z"))
CONFIG["biot"] = {"examples": False, "per_case": True}
# the summary pulls in the fits and the Biot runs of every case
TARGETS = ["results/A/fit/table.csv", "results/A2/fit/table.csv",
           "results/A/richardson/estimate.csv", "results/summary.md",
           "results/figures/A/load_K.png", "results/figures/A/ck_fit.png",
           "results/A/flow/fields_02_x.h5"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    require_binary("liggghts")
    work = tmp_path_factory.mktemp("wf")
    copy_workflow(work, CONFIG)
    snakemake(work, *TARGETS)
    return work


def test_thin_run_produces_every_stage(run):
    for case, loads, branches in (("A", LOADS, "LLLUU"), ("A2", (100, 500, 100), "LLU")):
        res = run / "results" / case
        assert (res / "dem" / "packing.data").is_file()
        nns = [f"{k:02d}" for k in range(1, len(loads) + 1)]
        for nn in ("00", *nns):
            assert (res / "dem" / f"snap_{nn}.h5").is_file()
            assert (res / "dem" / f"level_{nn}.restart").is_file()
        for nn in nns:
            assert (res / "pore" / f"solid_{nn}.h5").is_file()
            for axis in "xyz":
                assert (res / "pore" / f"fluid_{nn}_{axis}.h5").is_file()
                assert (res / "flow" / f"stokes_{nn}_{axis}.h5").is_file()
            assert (res / "upscale" / f"K_{nn}.h5").is_file()
        table = pd.read_csv(res / "fit" / "table.csv")
        assert list(table["load_kpa"]) == list(loads)
        assert "".join(table["branch"]) == branches
        assert table["converged"].all()
        assert (res / "fit" / "ck_fit.json").is_file()
        assert (run / "results" / "biot" / "cases" / f"{case}.h5").is_file()


def _dem_path(run, case):
    """(load_kpa, branch, DEM porosity, Snapshot) of every oedometric level of a case."""
    out = []
    for f in sorted((run / "results" / case / "dem").glob("snap_0[1-9].h5")):
        snap = read_snapshot(f)
        out.append((snap.load_kpa, snap.attrs["branch"],
                    float(read_artifact(f)["porosity"]), snap))
    return out


def test_porosity_falls_on_loading_and_unloading_lies_below(run):
    """DEM porosity of the snapshots (exact sphere geometry, not voxels). Measured
    (2026-12-15): A 0.4381 (100 L) > 0.4275 (500 L) > 0.4191 (1000 L); unloading 0.4255
    (500 U, 2.0e-3 below L) and 0.4358 (100 U, 2.3e-3 below); A2 0.4421 > 0.4304, 100 U
    0.4401 (2.0e-3 below). The voxel porosity of the table follows, with less margin
    (100 U is 2.6e-4 below 100 L on the 32^3 grid), so the DEM's is asserted."""
    for case in ("A", "A2"):
        path = _dem_path(run, case)
        loading = [eta for _, br, eta, _ in path if br == "L"]
        assert all(a > b for a, b in zip(loading, loading[1:], strict=False)), (case, path)
        on_load = {load: eta for load, br, eta, _ in path if br == "L"}
        for load, br, eta, _ in path:
            if br == "U":
                assert eta < on_load[load], (case, load)


def test_wall_stress_within_half_a_percent_of_target(run):
    """Read back through flowup.dem's reader: the top wall at its target (0.5 %), lateral
    walls fixed at the preparation's positions, the hydrostatic state at 50 kPa on all
    six walls, frictionless walls (case A) so the bottom carries what the top does.
    Measured (2026-12-15): top wall within 0.31 % of the target at every level (largest:
    A 100 kPa U, +0.305 %), bottom/top 1 +- 4e-4."""
    for case in ("A", "A2"):
        prep = read_snapshot(run / "results" / case / "dem" / "snap_00.h5")
        np.testing.assert_allclose(prep.wall_stress, 5e4, rtol=0.005)
        for load, _, _, snap in _dem_path(run, case):
            assert snap.target_stress == pytest.approx(load * 1e3)
            assert abs(snap.wall_stress[5] / snap.target_stress - 1) <= 0.005, (case, load)
            np.testing.assert_allclose(snap.wall_positions[:4], prep.wall_positions[:4],
                                       rtol=0, atol=1e-12)
            assert snap.wall_stress[4] / snap.wall_stress[5] == pytest.approx(1, abs=2e-3)


def test_K_falls_with_load_in_every_direction(run):
    """K_ii at the peak load (1000 kPa) over K_ii at the first load (100 kPa) of case A.

    Measured (2026-12-15): K11 0.845, K22 0.901, K33 0.888 (mean of the diagonal 0.878;
    the paper's A: 0.74-0.78). Bounds: every axis falls (< 1, the worst 9.9 % inside),
    and the mean of the three by more than 5 % (< 0.95): on this ~200-sphere sample one
    axis alone moved by +8 % between 100 and 300 kPa in a trial run, so a single axis gets
    no tighter bound; the mean of three has about 1/sqrt(3) of that scatter."""
    table = pd.read_csv(run / "results" / "A" / "fit" / "table.csv")
    first = table[(table["load_kpa"] == 100) & (table["branch"] == "L")].iloc[0]
    peak = table[(table["load_kpa"] == 1000) & (table["branch"] == "L")].iloc[0]
    ratios = {k: peak[k] / first[k] for k in ("K11", "K22", "K33")}
    assert all(0 < r < 1 for r in ratios.values()), ratios
    assert np.mean(list(ratios.values())) < 0.95, ratios


def test_ck_fit_exponent_is_positive(run):
    """The Carman-Kozeny exponents of A (mean of the diagonal, 5 snapshots) with their
    95 % confidence intervals: K rises with porosity.

    Measured (2026-12-15): alpha1 = 1.83, CI [-0.01, 3.68] (free prefactor, 3 degrees
    of freedom); alpha2 = 2.01, CI [0.81, 3.21] (anchored at 100 kPa). The paper: 6.14 and
    6.61 at 200^3 and 12 000 spheres; on a 32^3 grid of ~200 spheres the exponent is small
    and loose, so alpha1 > 0 is asserted, and the anchored interval excludes 0."""
    fit = json.loads((run / "results" / "A" / "fit" / "ck_fit.json").read_text())
    assert fit["n_rows"] == len(LOADS) and fit["n_excluded"] == 0
    raw, norm = fit["mean"]["raw"], fit["mean"]["normalized"]
    assert fit["alpha1"] == pytest.approx(raw["exponent"]) and fit["alpha1"] > 0
    lo, hi = raw["exponent_ci"]
    assert np.isfinite([lo, hi]).all() and lo < fit["alpha1"] < hi
    lo2, hi2 = norm["exponent_ci"]
    assert fit["alpha2"] == pytest.approx(norm["exponent"]) and 0 < lo2 < fit["alpha2"] < hi2


def test_biot_case_is_fed_by_the_fit_and_conserves_mass(run):
    """Example 6.1 with A's kappa(eta): the exponent is the fit's alpha2, the fields are
    finite and injected = stored + drained to round-off at every step. Measured
    (2026-12-15): alpha = 2.009, max|u| 0.963 mm and max|p| 607 kPa at t = 3 s, balance
    error 9.6e-14 m of 6.0 m injected (1.6e-14; bound 1e-12 for 1000 steps)."""
    fit = json.loads((run / "results" / "A" / "fit" / "ck_fit.json").read_text())
    metrics = json.loads((run / "results" / "biot" / "cases" / "A.json").read_text())
    assert metrics["alpha_ck"] == pytest.approx(fit["alpha2"], rel=1e-12)
    art = read_artifact(run / "results" / "biot" / "cases" / "A.h5")
    for name in ("profiles/u", "profiles/p", "profiles/eta", "profiles/kappa"):
        assert np.isfinite(art[name]).all(), name
    injected = np.asarray(art["series/injected"])
    assert injected.max() > 0
    balance = np.abs(injected - art["series/stored"] - art["series/drained"]).max()
    assert balance == pytest.approx(metrics["mass_balance_error"], rel=1e-9)
    assert balance < 1e-12 * injected.max(), (balance, injected.max())
    assert metrics["u_inf_mm"] > 0 and metrics["p_inf_kpa"] > 0


def _md_table(text: str, heading: str) -> pd.DataFrame:
    """The first Markdown table after ``heading`` in summary.md, as strings."""
    lines = text[text.index(heading):].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| "))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
    return pd.DataFrame(rows[2:], columns=rows[0])


def test_summary_shows_the_papers_values_for_case_A(run):
    """The paper's tables ship with the package: case A's rows carry the paper's porosity
    and K (Table 5) beside ours, and the fit table its alpha1 (Table 2)."""
    from flowup.report.paper import load_reference

    text = (run / "results" / "summary.md").read_text()
    paper = load_reference()
    ref = paper.upscaling[paper.upscaling["case"] == "A"]
    rows = _md_table(text, "### Case A\n")
    ours = rows[rows["η flowup [-]"] != "—"]
    assert len(ours) == len(LOADS)
    for _, r in ours.iterrows():
        hit = ref[(ref["load_kpa"] == float(r["load [kPa]"])) & (ref["branch"] == r["branch"])]
        assert len(hit) == 1, r.to_dict()
        assert float(r["η paper [-]"]) == pytest.approx(float(hit["porosity"].iloc[0]), abs=1e-6)
        k11 = next(c for c in rows.columns if c.startswith("K11 paper"))
        assert float(r[k11]) == pytest.approx(float(hit["K11"].iloc[0]) * 1e7, rel=1e-2)
        assert float(r["η ratio"]) > 0
    fits = _md_table(text, "## Carman-Kozeny fits")
    a = fits[fits.iloc[:, 0] == "A"].iloc[0]
    assert float(a["α1 paper [-]"]) == pytest.approx(6.14)
    assert float(a["α1 flowup [-]"]) > 0
    png = (run / "results" / "figures" / "A" / "load_K.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_richardson_estimate_from_a_finer_grid(run):
    """Snapshot 02 of A is solved again on 48^3 (32 * 1.5); the estimate combines both."""
    fine = run / "results" / "A" / "richardson" / "n48"
    assert (fine / "upscale" / "K_02.h5").is_file()
    assert not (fine / "upscale" / "K_01.h5").exists()
    assert not (run / "results" / "A2" / "richardson").exists()
    table = pd.read_csv(run / "results" / "A" / "richardson" / "estimate.csv")
    row = table.iloc[0]
    assert row["snap"] == 2 and row["load_kpa"] == 500
    assert row["ratio"] == pytest.approx(1.5, rel=1e-3)
    coarse = pd.read_csv(run / "results" / "A" / "fit" / "table.csv")
    # the coarse K of the estimate is the workflow's K of that snapshot (SI there; the
    # estimate table is in the paper's cm^2/(Pa s), 1e4 x at mu = 1 Pa s)
    assert row["K11_coarse"] == pytest.approx(
        1e4 * coarse.loc[coarse["snap"] == 2, "K11"].iloc[0], rel=1e-9)
    # independent of the estimate's own columns: K from the two upscale artifacts, the
    # order from the schema default (1, not set in CONFIG), the ratio from the voxel sizes;
    # for p = 1, K_ext = K_f + (K_f - K_c) / (r - 1)
    art_c = read_artifact(run / "results" / "A" / "upscale" / "K_02.h5")
    art_f = read_artifact(fine / "upscale" / "K_02.h5")
    k_c, k_f = 1e4 * art_c["K_diag"][0], 1e4 * art_f["K_diag"][0]
    # per-axis cells (pore.spacing default): the same refinement on every axis
    ratios = art_c["voxel_size"] / art_f["voxel_size"]
    assert art_c.units["voxel_size"] == "m" and np.ptp(ratios) < 1e-9 * ratios[0]
    r = float(ratios[0])
    assert row["order"] == 1.0 and row["ratio"] == pytest.approx(r, rel=1e-9)
    assert row["K11_fine"] == pytest.approx(k_f, rel=1e-9) and k_f != k_c
    assert row["K11_extrapolated"] == pytest.approx(k_f + (k_f - k_c) / (r - 1), rel=1e-9)
    assert bool(row["converged"])


def test_stage_artifacts_get_paraview_sidecars(run):
    """dem, pore and kept flow artifacts get NAME.xdmf (voxel and flow fields: +
    NAME.viz.h5)."""
    import xml.etree.ElementTree as ET

    res = run / "results" / "A"
    for f in (res / "dem" / "snap_02.h5", res / "pore" / "solid_02.h5",
              res / "pore" / "fluid_02_x.h5", res / "flow" / "fields_02_x.h5"):
        xdmf = f.with_suffix(".xdmf")
        assert xdmf.is_file(), xdmf
        ET.fromstring(xdmf.read_text())
        assert f.with_suffix(".viz.h5").is_file() == (f.parent.name != "dem")
    assert "ParaView: " in (run / "logs" / "flow" / "A" / "fields_02_x.log").read_text()
    # the flow view sits where its domain is (trimmed, padded), not at the origin
    origin = {f: ET.fromstring((res / f).read_text()).find(".//Geometry/DataItem").text.split()
              for f in ("pore/fluid_02_x.xdmf", "flow/fields_02_x.xdmf", "pore/solid_02.xdmf")}
    assert origin["flow/fields_02_x.xdmf"] == origin["pore/fluid_02_x.xdmf"]
    assert origin["flow/fields_02_x.xdmf"] != origin["pore/solid_02.xdmf"]


def test_full_flow_fields_kept_only_where_asked(run):
    """Every solve keeps its summary; the full fields only for flow.keep_fields (the
    temp() originals are gone once upscaled), Richardson fine solves included."""
    from flowup.flow.io import read_stokes, read_stokes_summary

    levels = {"A": len(LOADS), "A2": len(CONFIG["cases"]["A2"]["dem"]["loads_kpa"])}
    for case, n in levels.items():
        flow = run / "results" / case / "flow"
        assert sorted(p.name for p in flow.glob("stokes_*.h5")) == [
            f"stokes_{i:02d}_{a}.h5" for i in range(1, n + 1) for a in "xyz"]
        assert not list(flow.glob("tmp/*.h5")), list(flow.glob("tmp/*"))
        assert not (flow / "stokes_02_x.xdmf").exists()
        summary = read_stokes_summary(flow / "stokes_02_x.h5")
        assert summary.converged and summary.velocity_mean[0] > 0
    kept = sorted(p.name for p in (run / "results" / "A" / "flow").glob("fields_*.h5")
                  if not p.name.endswith(".viz.h5"))  # the ParaView sidecar beside it
    assert kept == ["fields_02_x.h5"]
    assert not list((run / "results" / "A2" / "flow").glob("fields_*"))
    assert not list((run / "results" / "A" / "richardson").rglob("fields_*.h5"))
    full = read_stokes(run / "results" / "A" / "flow" / "fields_02_x.h5")
    summary = read_stokes_summary(run / "results" / "A" / "flow" / "stokes_02_x.h5")
    assert full.pressure.shape == summary.shape
    assert full.iterations == summary.iterations


def test_unkeeping_fields_reruns_nothing(run):
    cfg = yaml.safe_load((run / "config" / "cases.yaml").read_text())
    cfg["cases"]["A"]["flow"] = {"keep_fields": []}
    (run / "config" / "cases.yaml").write_text(yaml.safe_dump(cfg))
    try:
        out = snakemake(run, "-n", *TARGETS[:3])
        assert "Nothing to be done" in out.stdout + out.stderr
    finally:
        (run / "config" / "cases.yaml").write_text(yaml.safe_dump(CONFIG))


def test_job_logs_show_progress(run):
    dem = (run / "logs" / "dem" / "A" / "level_02.log").read_text()
    assert re.search(r"A level 02 \(500(\.0)? kPa, L\): FLOWUP_\w+ .*\| step \d+, "
                     r"top-wall stress \S+ Pa \(target 5e\+05 Pa", dem), dem[-2000:]
    flow = (run / "logs" / "flow" / "A" / "stokes_02_x.log").read_text()
    assert re.search(r"it +\d+ +(est|true) rel\. residual", flow), flow[-2000:]


def test_switching_sidecars_off_reruns_nothing(run):
    cfg = yaml.safe_load((run / "config" / "cases.yaml").read_text())
    cfg["viewable"] = {"dem": False, "pore": False, "flow": False}
    (run / "config" / "cases.yaml").write_text(yaml.safe_dump(cfg))
    try:
        out = snakemake(run, "-n", *TARGETS)
        assert "Nothing to be done" in out.stdout + out.stderr
    finally:
        (run / "config" / "cases.yaml").write_text(yaml.safe_dump(CONFIG))


def test_inspect_prints_every_artifact(run):
    files = sorted(f for f in (run / "results").rglob("*.h5") if not f.name.endswith(".viz.h5"))
    assert len(files) >= 2 * (4 + 3 * 4)
    out = subprocess.run([str(BIN / "flowup"), "inspect", *map(str, files)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-2000:]
    assert out.stdout.count("flowup_version = ") == len(files)
    assert "units=" in out.stdout


def test_second_run_does_nothing(run):
    out = snakemake(run, "-n", *TARGETS)
    assert "Nothing to be done" in out.stdout + out.stderr


def test_editing_one_case_reruns_only_that_case(run):
    cfg = yaml.safe_load((run / "config" / "cases.yaml").read_text())
    cfg["cases"]["A2"]["pore"] = {"trim": 0.03}
    (run / "config" / "cases.yaml").write_text(yaml.safe_dump(cfg))
    try:
        out = snakemake(run, "-n", *TARGETS)
        text = out.stdout + out.stderr
        outputs = [f for line in re.findall(r"^\s+output: (.+)$", text, re.M)
                   for f in line.split(", ")]
        assert outputs, text[-3000:]
        # A2's chain, its fit and Biot run, and the report that gathers all cases; nothing of A
        assert not any("/A/" in o or "/A." in o for o in outputs), outputs
        assert any("/A2/" in o for o in outputs)
        assert not any("/dem/" in o for o in outputs), "a pore edit must not rerun the DEM"
        assert any("/pore/" in o for o in outputs)
    finally:
        (run / "config" / "cases.yaml").write_text(yaml.safe_dump(CONFIG))


def dry_run_default_config(tmp_path, *args):
    """`snakemake -n` of the shipped config/cases.yaml in a copy of the workflow; its log."""
    copy_workflow(tmp_path)
    shutil.copy2(ROOT / "config" / "cases.yaml", tmp_path / "config" / "cases.yaml")
    out = subprocess.run([SNAKEMAKE, "-n", *args], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout + out.stderr


def test_default_config_dry_run_lists_all_stages_for_all_cases(tmp_path):
    text = dry_run_default_config(tmp_path, "--cores", "2")
    for rule in ("dem_packing", "dem_prepare", "dem_level", "dem_removal_sets", "dem_remove",
                 "pore_voxelize", "pore_geometry", "flow_stokes", "upscale_K", "fit_table",
                 "fit_ck", "biot_example", "biot_case", "report_summary",
                 "richardson_estimate", "comparison_table"):
        assert re.search(rf"^{rule}\s+\d+", text, re.M), f"{rule} missing from the DAG"
    # the Richardson and comparison chains run through the rules of the main chain
    jobs = {out: rule for rule, out in re.findall(
        r"^rule (\w+):\n(?:\s+input: .*\n)?\s+output: ([^,\n]+)", text, re.M)}
    for out, rule in (("results/A/richardson/n96/pore/solid_01.h5", "pore_voxelize"),
                      ("results/A/richardson/n96/flow/stokes_01_x.h5", "flow_stokes"),
                      ("results/A/comparison/hybge-flow3d/n96/upscale/K_01.h5", "upscale_K")):
        assert jobs.get(out) == rule, (out, jobs.get(out))
    for case in ("A", "B1", "B2", "C", "D", "D.r"):
        assert f"results/{case}/fit/table.csv" in text


def test_run_cases_dry_run_has_only_the_selected_chains(tmp_path):
    """`--config 'run_cases=[C,D.r]'`: the chains of C, D and D.r (D.r's snapshots come from
    D's DEM) and a summary over them; nothing of A, B1, B2."""
    text = dry_run_default_config(tmp_path, "--cores", "2", "--config", "run_cases=[C,D.r]")
    for case in ("C", "D", "D.r"):
        assert f"results/{case}/fit/table.csv" in text
    for case in ("A", "B1", "B2"):
        assert f"results/{case}/" not in text
    assert re.search(r"^report_summary\s+1", text, re.M)


def test_slurm_profile_dry_runs(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm")
    text = dry_run_default_config(tmp_path, "--profile", "profiles/slurm", "--cores", "8")
    # 321 solves of the main chain, 3 of the Richardson grid, 3 of the comparison
    assert re.search(r"^flow_stokes\s+327", text, re.M)
    # the profile's runtime of flow_stokes holds for the fine-grid solves too
    fine = re.search(r"^rule flow_stokes:\n(?:(?!^rule ).)*?output: results/A/richardson/"
                     r"(?:(?!^rule ).)*?resources: ([^\n]+)", text, re.M | re.S)
    assert fine and "runtime=120" in fine.group(1), fine
    # the default dem.ranks = 1: one-task jobs, no MPI launcher
    assert "tasks=1" in text and "mpi=" not in text


def test_slurm_profile_dem_ranks_are_mpi_tasks(tmp_path):
    """dem.ranks = 3: the DEM jobs ask SLURM for 3 tasks of one CPU and name srun as the MPI
    launcher; the memory request is the rule's estimate for 3 ranks."""
    pytest.importorskip("snakemake_executor_plugin_slurm")
    cfg = tiny_config()
    cfg["defaults"]["dem"]["ranks"] = 3
    copy_workflow(tmp_path, cfg)
    # --cores lifts the dry run's default cap of one thread per job
    out = subprocess.run([SNAKEMAKE, "-n", "--profile", "profiles/slurm", "--cores", "8",
                          "results/A/dem/snap_01.h5"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    jobs = re.findall(r"^rule (\w+):\n(.*?)(?=^\S|\Z)", out.stdout + out.stderr, re.M | re.S)
    dem = {rule: body for rule, body in jobs if rule in ("dem_prepare", "dem_level")}
    assert set(dem) == {"dem_prepare", "dem_level"}
    from flowup.config import resolve_cases
    from flowup.dem.packing import estimate_memory_mb

    # LIGGGHTS estimate + the job's Python (DEM_JOB_PYTHON_MB in workflow/rules/dem.smk)
    mem = estimate_memory_mb(resolve_cases(cfg)["A"]["dem"], 3) + 500
    for body in dem.values():
        assert "threads: 3" in body
        assert "tasks=3," in body and "cpus_per_task=1," in body and "mpi=srun" in body
        assert f"mem_mb={mem}," in body
    packing = dict(jobs)["dem_packing"]
    assert "mpi=" not in packing and "tasks=" not in packing


def test_paper_overlay_dry_runs(tmp_path):
    """`make paper`: config/paper.yaml over cases.yaml sizes every case for the paper and
    drops what cannot run on a 24 GB machine (the 400^3 Richardson solves)."""
    copy_workflow(tmp_path)
    for name in ("cases.yaml", "paper.yaml"):
        shutil.copy2(ROOT / "config" / name, tmp_path / "config" / name)
    out = subprocess.run([SNAKEMAKE, "-n", "--cores", "2", "--configfile", "config/paper.yaml"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    text = out.stdout + out.stderr
    # 321 of the main chain, 3 of the comparison (as-printed at 200^3)
    assert re.search(r"^flow_stokes\s+324", text, re.M)
    assert re.search(r"^dem_level\s+95", text, re.M)
    assert "richardson" not in text
    # 200^3 domains: the Stokes reservation is the paper-size estimate (quick: ~0.5 GB)
    mem = {int(m) for m in re.findall(r"^rule flow_stokes:\n.*?mem_mb=(\d+)", text,
                                      re.M | re.S)}
    assert mem and min(mem) > 4000, mem
    for case in ("A", "B1", "B2", "C", "D", "D.r"):
        assert f"results/{case}/fit/table.csv" in text


def test_converged_overlay_dry_runs(tmp_path):
    """config/converged.yaml over paper.yaml: every case on the cut-cell boundary at half
    the paper's grid (C, whose spheres are 0.794 times A's, at A's voxels per diameter) with
    the eq19 upscaling, A's and C's snapshot 01 again at the paper's 200^3 as their
    Richardson checks, and no conventions comparison (cut cells refuse the hybge-flow3d
    formula)."""
    from flowup.config import load_configs, resolve_cases, richardson_grid_n

    layers = [ROOT / "config" / n for n in ("cases.yaml", "paper.yaml", "converged.yaml")]
    cases = resolve_cases(load_configs(layers))
    for name, case in cases.items():
        assert case["flow"]["boundary"] == "cutcell", name
        assert case["upscale"]["formula"] == "eq19", name
        assert case["dem"]["box_length"] == pytest.approx(1e-2), name  # the paper's size
        # the same voxels per diameter in every case: grid_n x radius (relative to A's)
        scale = case["dem"]["radius_scale"] / cases["A"]["dem"]["radius_scale"]
        assert case["pore"]["grid_n"] * scale == pytest.approx(100, abs=0.1), name
    for name in ("A", "C"):
        assert cases[name]["richardson"]["snapshots"] == ["01"], name
        assert richardson_grid_n(cases[name]) == 200, name
    assert not cases["A"]["comparison"]["snapshots"]
    copy_workflow(tmp_path)
    for layer in layers:
        shutil.copy2(layer, tmp_path / "config" / layer.name)
    out = subprocess.run([SNAKEMAKE, "-n", "--cores", "2", "--configfile", "config/paper.yaml",
                          "config/converged.yaml"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    text = out.stdout + out.stderr
    # 321 of the main chain and 3 on each Richardson grid; the snapshot is an input of every
    # cut-cell solve
    assert re.search(r"^flow_stokes\s+327", text, re.M)
    assert re.search(r"^richardson_estimate\s+2", text, re.M)
    assert "/comparison/" not in text
    stokes = re.findall(r"^rule flow_stokes:\n\s+input: (.+)$", text, re.M)
    assert stokes and all("/dem/snap_" in line for line in stokes)
    assert any("/richardson/n200/" in line for line in stokes)
    # the run's merged config comes first: `flowup status` counts against it from the start
    priority = {int(p) for rule, p in re.findall(
        r"^rule (\w+):\n(?:\s+\w+: .*\n)*?\s+priority: (\d+)$", text, re.M)
        if rule != "report_config"}
    ours = re.search(r"^rule report_config:\n(?:\s+\w+: .*\n)*?\s+priority: (\d+)$", text,
                     re.M)
    assert ours and int(ours.group(1)) > max(priority), (ours, max(priority))


@pytest.mark.parametrize("comparison", [{"snapshots": ["01"]},
                                        {"snapshots": ["01", "02"], "grid_n": 64}])
def test_disk_plan_lists_what_the_dag_makes(tmp_path, comparison):
    """The disk estimate (flowup.disk, checked before the first job) plans exactly the
    pore, flow and upscale files of the DAG, in every chain: main, Richardson grid and
    comparison (there the 96^3 grid and as-printed K of A/01 are the Richardson chain's;
    on 64^3 it makes its own rule-I grids and both conventions' K)."""
    from flowup import disk
    from flowup.config import resolve_cases, viewable

    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    cfg["cases"]["A"]["comparison"] = comparison
    copy_workflow(tmp_path, cfg)
    out = subprocess.run([SNAKEMAKE, "-n", "--cores", "2"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    dag = {f for line in re.findall(r"^\s+output: (.+)$", out.stdout + out.stderr, re.M)
           for f in line.split(", ") if re.search(r"/(pore|flow|upscale)/", f)}
    planned = {f"results/{p.path}" for p in disk.planned_artifacts(resolve_cases(cfg),
                                                                 viewable(cfg))
               if re.search(r"/(pore|flow|upscale)/", p.path) and not p.path.endswith(".viz.h5")}
    assert planned == dag, (sorted(planned - dag)[:5], sorted(dag - planned)[:5])
    own = {f for f in dag if "/comparison/n64/pore/solid_" in f}
    assert own == ({"results/A/comparison/n64/pore/solid_01.h5",
                    "results/A/comparison/n64/pore/solid_02.h5"} if "grid_n" in comparison
                   else set())
