"""Report figures: each figure function writes a PNG and a PDF from small synthetic data."""

from pathlib import Path

import numpy as np
import pytest

from flowup.biot.io import read_result
from flowup.biot.study import example_names
from flowup.report import build as B
from flowup.report import figures as F
from flowup.report import synthetic as S
from flowup.report.data import read_case_table

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    res = S.make_results_tree(root)
    paper = S.write_paper_reference(root / "reference")
    return res, paper


def assert_figure(paths, stem: Path):
    assert [p.name for p in paths] == [stem.name + ".png", stem.name + ".pdf"]
    png, pdf = paths
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 5000
    assert pdf.read_bytes()[:5] == b"%PDF-"


def test_case_figures_with_paper_overlay(tree):
    res, paper = tree
    out = {k: res / "figures" / "A" / f"{k}.png" for k in ("load_porosity", "load_K", "porosity_K")}
    paths = B.make_case_figures(res / "A" / "fit" / "table.csv", "A", out, paper=paper)
    assert len(paths) == 6
    for k in out:
        assert_figure([p for p in paths if p.stem == k], res / "figures" / "A" / k)


def test_case_figures_without_paper_case(tree):
    res, paper = tree
    out = {"load_K": res / "figures" / "C" / "load_K.png"}
    paths = B.make_case_figures(res / "C" / "fit" / "table.csv", "NOPE", out, paper=paper)
    assert_figure(paths, res / "figures" / "C" / "load_K")


def test_derived_case_figures_and_removal(tree):
    res, paper = tree
    stem = res / "figures" / "D.r" / "removal"
    paths = B.make_removal_figure(res / "D.r" / "fit" / "table.csv", res / "A" / "fit" /
                                  "table.csv", "D.r", "A", stem.with_suffix(".png"), paper=paper)
    assert_figure(paths, stem)
    out = {"load_porosity": res / "figures" / "D.r" / "load_porosity.png"}
    assert len(B.make_case_figures(res / "D.r" / "fit" / "table.csv", "D.r", out,
                                   paper=paper)) == 2


def test_overview(tree):
    res, paper = tree
    stem = res / "figures" / "overview"
    paths = B.make_overview({c: res / c / "fit" / "table.csv" for c in ("A", "C")},
                            stem.with_suffix(".png"), paper=paper)
    assert_figure(paths, stem)


@pytest.mark.parametrize("case", ["A", "D.r"])
def test_ck_fit_figure(tree, case):
    res, paper = tree
    stem = res / "figures" / case / "ck_fit"
    paths = B.make_ck_figure(res / case / "fit" / "table.csv", res / case / "fit" /
                             "ck_fit.json", case, stem, paper=paper)
    assert_figure(paths, stem)


def test_biot_figures(tree):
    res, _ = tree
    ex = res / "biot" / "examples"
    stem = res / "figures" / "biot" / "profiles"
    assert_figure(B.make_biot_profiles(ex / "ex61_ck0.h5", "ex61_ck0", stem), stem)
    stem = res / "figures" / "biot" / "alpha_comparison"
    paths = B.make_biot_comparison(
        {f"alpha {a}": ex / f"ex61_ck{a}.h5" for a in (0, 5, 7)}, stem, 3.0, "t")
    assert_figure(paths, stem)


def test_geometry_figures(tree):
    res, _ = tree
    stem = res / "figures" / "A" / "assembly"
    assert_figure(B.make_assembly_figure(res / "A" / "dem" / "snap_01.h5", stem, "A"), stem)
    stem = res / "figures" / "A" / "flow_slices"
    paths = B.make_flow_figure({"100 kPa": res / "A" / "flow" / "stokes_01_x.h5",
                                "500 kPa": res / "A" / "flow" / "stokes_05_x.h5"}, stem, "A")
    assert_figure(paths, stem)


def test_plot_functions_accept_frames_directly(tmp_path):
    table = read_case_table_from_frame(tmp_path)
    paths = F.plot_porosity_K(table, "X", tmp_path / "pk.png")
    assert paths[0].suffix == ".png" and paths[1].suffix == ".pdf"


def read_case_table_from_frame(tmp_path):
    df = S.table_frame("X", loads=(100, 200, 100))
    df.to_csv(tmp_path / "t.csv", index=False)
    return read_case_table(tmp_path / "t.csv")


def test_sphere_sections():
    pos = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.5], [2.0, 2.0, 3.0]])
    rad = np.array([1.0, 1.0, 0.5])
    centres, r = F.sphere_sections(pos, rad, normal=2, coord=0.0)
    assert centres.tolist() == [[0.0, 0.0], [1.0, 1.0]]
    np.testing.assert_allclose(r, [1.0, np.sqrt(0.75)])


def test_velocity_slice_contains_flow_axis():
    fluid = np.ones((4, 3, 2), bool)
    speed = np.arange(24, dtype=float).reshape(4, 3, 2)
    img, normal, first, idx = F.velocity_slice(fluid, speed, axis=0)
    assert normal == 2 and first == 0 and idx == 1
    assert img.shape == (3, 4)  # rows: y, columns: x (the flow axis)
    assert img[2, 3] == speed[3, 2, 1]


def test_biot_profiles_reader(tmp_path):
    h5, _ = S.write_biot(tmp_path / "s.h5", "ex61_ck5")
    prof = read_result(h5)
    assert prof.u.shape[1] == prof.x_nodes.size == prof.p.shape[1] + 1
    assert abs(prof.times[prof.index_at(3.0)] - 3.0) < 1e-9


@pytest.mark.integration
def test_report_rules_build_a_dag(tmp_path):
    """The report rules resolve for a small config (dry run, report rules only)."""
    import shutil
    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[1]
    work = tmp_path / "main"
    work.mkdir()
    shutil.copy(repo / "Snakefile", work / "Snakefile")
    shutil.copytree(repo / "workflow", work / "workflow")
    (work / "config").mkdir()
    (work / "config" / "cases.yaml").write_text(
        "profile: quick\nprofiles:\n  quick: {box_length: 4.64e-3, grid_n: 48}\n"
        "defaults:\n  dem: {loads_kpa: [100, 200, 100]}\n"
        "cases:\n  A: {}\n  D.r:\n    derived_from: A\n"
        "    removal: {loads_kpa: [100], porosity_targets: [0.39, 0.41]}\n"
    )
    res = work / "results"
    for case, snaps in (("A", ("01", "02", "03")), ("D.r", ("01r1", "01r2"))):
        removal = [(100.0, 1, 0.39), (100.0, 2, 0.41)] if case == "D.r" else ()
        t = S.table_frame(case, loads=(100, 200, 100), removal=removal)
        (res / case / "fit").mkdir(parents=True)
        t.to_csv(res / case / "fit" / "table.csv", index=False)
        S.write_ck_fit(t, res / case / "fit" / "ck_fit.json")
        S.write_snapshot(res / case / "dem" / f"snap_{snaps[0]}.h5", n=5)
        for snap in snaps:
            for a, ax in enumerate("xyz"):  # the summary's declared inputs: every solve
                S.write_stokes(res / case / "flow" / f"stokes_{snap}_{ax}.h5", 6, a)
    for study in example_names():
        S.write_biot(res / "biot" / "examples" / f"{study}.h5", study, M=4)
    for case in ("A", "D.r"):
        S.write_biot(res / "biot" / "cases" / f"{case}.h5", M=4)
    snakemake = Path(sys.executable).with_name("snakemake")
    rules = ["report_case_figures", "report_overview", "report_removal", "report_ck",
             "report_geometry", "report_biot_profiles", "report_biot_compare", "report_summary",
             "report_config"]
    out = subprocess.run(
        [str(snakemake), "-n", "--nolock", "--allowed-rules", *rules],
        cwd=work, capture_output=True, text=True, timeout=120,
    )
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    counts = {}
    for line in text.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[0] in rules and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    assert counts == {"report_case_figures": 2, "report_overview": 1, "report_removal": 1,
                      "report_ck": 2, "report_geometry": 2, "report_biot_profiles": 9,
                      "report_biot_compare": 4, "report_summary": 1, "report_config": 1}, text
