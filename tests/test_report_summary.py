"""Summary tables, paper reference, readers of tables/fits/Biot results."""

import json

import numpy as np
import pytest

from flowup.biot.study import example_names
from flowup.fit.io import TableError
from flowup.io import ArtifactError
from flowup.report import build as B
from flowup.report import synthetic as S
from flowup.report.data import KMEAN_PAPER, paper_table, read_case_fit, read_solves, to_paper
from flowup.report.paper import find_reference_dir, load_reference, shipped_reference_dir
from flowup.report.summary import build_summary, case_comparison, fmt, interval


@pytest.fixture
def paper_dir(tmp_path):
    return S.write_paper_reference(tmp_path / "reference")


def test_paper_reference_scaled(paper_dir):
    ref = load_reference(paper_dir)
    assert ref.available and ref.notes == ()
    a = ref.case_table("A")
    assert len(a) == 5 and set(a["branch"]) == {"L", "U"}
    assert a.loc[0, "K11"] == pytest.approx(9.75e-7)
    assert ref.case_table("D.r")["removal_set"].tolist() == [1, 2]
    assert ref.ck.loc["A", "C1"] == pytest.approx(0.329e-3)
    assert ref.ck.loc["A", "C2"] == pytest.approx(9.51e-7)
    assert ref.biot4["lambda_Pa"].iloc[0] == pytest.approx(2.8846e7)
    assert ref.biot3.set_index("alpha_CK").loc[7.0, "p_inf_kpa"] == pytest.approx(625.019)


def test_paper_reference_missing_degrades(tmp_path, monkeypatch):
    monkeypatch.delenv("FLOWUP_PAPER_REFERENCE", raising=False)
    ref = load_reference(tmp_path / "nowhere")
    assert not ref.available and ref.notes and ref.case_table("A").empty
    monkeypatch.setenv("FLOWUP_PAPER_REFERENCE", str(tmp_path / "elsewhere"))
    assert find_reference_dir() == (tmp_path / "elsewhere").resolve()


def test_shipped_reference(monkeypatch):
    monkeypatch.delenv("FLOWUP_PAPER_REFERENCE", raising=False)
    d = find_reference_dir()
    assert d == shipped_reference_dir() and (d / "paper_upscaling.csv").is_file()
    ref = load_reference()
    assert set(ref.ck.index) >= {"A", "B1", "B2", "C", "D", "D.r"}
    assert len(ref.case_table("A")) == 19 and len(ref.case_table("D.r")) == 12


def test_to_paper_units_grain():
    # 1e-10 m^2/(Pa s) with mu = 1 Pa s -> 1e-6 cm^2/(Pa s), whatever the box
    assert float(to_paper(1e-10, 1.0)) == pytest.approx(1e-6)
    assert float(to_paper(1e-10, 2.0)) == pytest.approx(2e-6)


def test_paper_table_columns():
    t = paper_table(S.table_frame("A"), viscosity=2.0)
    assert t["K11_paper"].tolist() == pytest.approx((2e4 * t["K11"]).tolist())
    mean = t[["K11_paper", "K22_paper", "K33_paper"]].mean(axis=1)
    assert t[KMEAN_PAPER].tolist() == pytest.approx(mean.tolist())


def test_case_fit_in_paper_units_and_band(tmp_path):
    t = S.table_frame("A")
    path = S.write_ck_fit(t, tmp_path / "ck_fit.json")
    f = read_case_fit(path, viscosity=1.0)
    si = json.loads(path.read_text())
    assert f.C1 == pytest.approx(1e4 * si["C1"]) and f.alpha1 == si["alpha1"]
    assert f.C2 == pytest.approx(1e4 * si["C2"]) and f.raw.n == int(t["converged"].sum())
    assert f.raw.prefactor_ci[0] == pytest.approx(1e4 * si["mean"]["raw"]["prefactor_ci"][0])
    # the band of the fit stage: around the law, pinned at eta0 for the anchored fit
    grid = np.linspace(0.37, 0.39, 5)
    fit, lo, hi = f.raw.mean_band(grid)
    assert np.all(lo < fit) and np.all(fit < hi) and fit == pytest.approx(f.raw(grid))
    fit, lo, hi = f.normalized.mean_band(np.array([f.eta0]))
    assert lo[0] == pytest.approx(hi[0]) == pytest.approx(f.C2)


def test_case_comparison_ratios_and_units(paper_dir):
    ref = load_reference(paper_dir)
    rows = ref.case_table("A").copy()
    for k in ("K11", "K22", "K33"):
        rows[f"{k}_paper"] = rows[k] * 1.1
    rows[KMEAN_PAPER] = rows[["K11_paper", "K22_paper", "K33_paper"]].mean(axis=1)
    rows["converged"] = True
    rows = rows.drop(columns=["K11", "K22", "K33"])
    table = case_comparison(rows, ref.case_table("A"))
    assert "K11 paper [1e-7 Pa⁻¹ s⁻¹ cm²]" in table.columns
    assert "η paper [-]" in table.columns and "load [kPa]" in table.columns
    i = table.columns.index("K22 ratio")
    assert {r[i] for r in table.rows} == {"1.100"}
    assert table.rows[0][table.columns.index("K11 paper [1e-7 Pa⁻¹ s⁻¹ cm²]")] == "9.75"


def _stokes(res, case):
    return {(case, s, a): res / case / "flow" / f"stokes_{s}_{a}.h5"
            for s in ("01", "05") for a in "xyz"}


def test_summary_document(tmp_path, paper_dir):
    res = S.make_results_tree(tmp_path, cases=("A",), derived=None)
    out = B.make_summary(
        {"A": res / "A" / "fit" / "table.csv"},
        {"A": res / "A" / "fit" / "ck_fit.json"},
        res / "summary.md", res / "summary.html",
        biot_example_paths={s: res / "biot" / "examples" / f"{s}.json"
                            for s in example_names()},
        biot_case_paths={"A": res / "biot" / "cases" / "A.json"},
        stokes_paths=_stokes(res, "A"), paper=paper_dir,
        provenance={"config_hash": "0123abcd"},
    )
    md = out[0].read_text()
    html = out[1].read_text()
    assert "| load [kPa] | branch | converged | η flowup [-] | η paper [-] |" in md
    assert "C1 paper [1e-3 Pa⁻¹ s⁻¹ cm²]" in md and "| A | " in md
    assert "‖p(·,3)‖∞ [kPa] paper" in md and "625.019" in md
    assert "| ex63_soft_eta050 | 1.5 | 1 |" in md  # a Table-4 row, matched by lambda
    assert "(A) snapshot 01, axis y: not converged" in md
    assert "table row marked not converged" in md and "(snapshot 02)" in md
    assert "0123abcd" in md and "matplotlib" in md
    ci = json.loads((res / "A" / "fit" / "ck_fit.json").read_text())["mean"]["raw"]
    assert interval(ci["exponent_ci"]) in md and interval(ci["exponent_ci"]).startswith("[")
    assert md.count("\n|---") == html.count("<table>")
    assert "<td>625.019</td>" in html


def test_summary_without_reference(tmp_path):
    t = paper_table(S.table_frame("A"))
    doc = build_summary({"A": t}, {}, load_reference(tmp_path / "none"))
    md = doc.to_markdown()
    assert "paper reference tables not found" in md
    assert "The paper has no case of this name" in md


def test_read_solves(tmp_path):
    S.write_stokes(tmp_path / "stokes_01_x.h5", 8, 0, converged=False)
    S.write_stokes(tmp_path / "stokes_01_y.h5", 8, 1)
    s = read_solves({("A", "01", "x"): tmp_path / "stokes_01_x.h5",
                     ("A", "01", "y"): tmp_path / "stokes_01_y.h5"})
    assert s["converged"].tolist() == [False, True] and s["axis"].tolist() == ["x", "y"]
    (tmp_path / "stokes_02_x.h5").write_bytes(b"broken")
    with pytest.raises(ArtifactError, match="stokes_02_x.h5"):
        read_solves({("A", "02", "x"): tmp_path / "stokes_02_x.h5"})


def _summary_inputs(res):
    return dict(
        table_paths={"A": res / "A" / "fit" / "table.csv"},
        fit_paths={"A": res / "A" / "fit" / "ck_fit.json"},
        out_md=res / "summary.md",
        biot_example_paths={s: res / "biot" / "examples" / f"{s}.json"
                            for s in example_names()},
        biot_case_paths={"A": res / "biot" / "cases" / "A.json"},
        stokes_paths=_stokes(res, "A"),
    )


@pytest.mark.parametrize("victim,error", [
    ("A/fit/table.csv", TableError), ("A/fit/ck_fit.json", ArtifactError),
    ("biot/examples/ex61_ck5.json", ArtifactError), ("biot/cases/A.json", ArtifactError),
    ("A/flow/stokes_05_z.h5", ArtifactError)])
@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_summary_fails_on_a_bad_input_naming_it(tmp_path, paper_dir, victim, error, damage):
    res = S.make_results_tree(tmp_path, cases=("A",), derived=None)
    target = res / victim
    if damage == "missing":
        target.unlink()
    else:
        target.write_bytes(b"\x00 not what the stage writes")
    with pytest.raises(error, match=target.name):
        B.make_summary(**_summary_inputs(res), paper=paper_dir)
    assert not (res / "summary.md").exists()


def test_summary_fails_on_a_fit_without_its_keys(tmp_path, paper_dir):
    res = S.make_results_tree(tmp_path, cases=("A",), derived=None)
    fit = res / "A" / "fit" / "ck_fit.json"
    data = json.loads(fit.read_text())
    del data["mean"]["raw"]["rmse_log"]
    fit.write_text(json.dumps(data))
    with pytest.raises(ArtifactError, match=r"ck_fit.json.*rmse_log"):
        B.make_summary(**_summary_inputs(res), paper=paper_dir)


def test_fmt():
    assert fmt(float("nan")) == "—" and fmt(None) == "—" and fmt(0.123456, 3, "f") == "0.123"
    assert interval((-0.0111, 3.68)) == "[-0.0111, 3.68]"


def test_summary_lists_the_richardson_estimate(tmp_path, paper_dir):
    from flowup.upscale.io import richardson_table
    from flowup.upscale.richardson import richardson

    res = S.make_results_tree(tmp_path, cases=("A",), derived=None)
    Kc, Kf = np.array([1.0e-10, 1.1e-10, 0.9e-10]), np.array([1.2e-10, 1.3e-10, 1.0e-10])
    entry = {"snap": "01", "load_kpa": 100.0, "branch": "L", "ratio": 2.0, "order": 1.0,
             "porosity": (0.36, 0.37), "converged": True, "viscosity": 1.0,
             "K_diag": richardson(Kc, Kf, 2.0, 1.0)}
    csv = tmp_path / "estimate.csv"
    richardson_table([entry]).to_csv(csv, index=False)
    md = B.make_summary({"A": res / "A" / "fit" / "table.csv"},
                        {"A": res / "A" / "fit" / "ck_fit.json"}, res / "summary.md",
                        paper=paper_dir,
                        richardson_paths={"A": csv})[0].read_text()
    assert "# Discretization error of K (Richardson, two grids)" in md
    # K11: coarse 1e-10 -> 1e-6 paper units (x1e7: 10), fine 12, extrapolated 14
    assert "| A | 01 | 100 | L | 2 | 1 | 0.36 | 0.37 | 10 | 12 | 14 | 14.3 % | 50 % |" in md


def test_case_comparison_shows_the_whole_grid_porosity(paper_dir):
    from flowup.report.paper import load_reference

    t = paper_table(S.table_frame("A").assign(porosity_rule_I=lambda d: d["porosity"] + 0.02))
    paper = load_reference(paper_dir)
    table = case_comparison(t, paper.case_table("A"))
    assert "η whole grid [-]" in table.columns and "η whole ratio" in table.columns
    doc = build_summary({"A": t}, {}, paper).to_markdown()
    assert "(whole grid before trimming: " in doc


def test_case_paragraph_names_the_flow_boundary(paper_dir):
    from flowup.report.paper import load_reference

    t = paper_table(S.table_frame("A").assign(boundary="cutcell", conventions="as-printed"))
    doc = build_summary({"A": t}, {}, load_reference(paper_dir)).to_markdown()
    assert "K conventions: as-printed (docs/upscale.md). Flow boundary: cutcell" in doc


def test_table2_labels_a_case_solved_along_some_axes(paper_dir):
    """A case with flow.axes [x] has a K11 fit, not the mean of three: Table 2 says so."""
    from flowup.report.summary import ck_comparison

    t = S.table_frame("A")
    fit = read_case_fit(S.write_ck_fit(t, paper_dir.parent / "ck_fit.json"))
    ref = load_reference(paper_dir)
    table = ck_comparison({"A": fit, "B1": fit}, ref.ck,
                          {"A": ("K11",), "B1": ("K11", "K22", "K33")})
    assert [r[0] for r in table.rows] == ["A (mean of K11)", "B1"]
    assert "solved only those axes" in table.caption
    assert "solved only" not in ck_comparison({"A": fit}, ref.ck).caption


def test_summary_names_the_shipped_reference_without_a_machine_path(paper_dir):
    from flowup.report.paper import shipped_reference_dir

    t = paper_table(S.table_frame("A"))
    shipped = build_summary({"A": t}, {}, load_reference(shipped_reference_dir())).to_markdown()
    assert "| paper reference | shipped with flowup (flowup/data/paper) |" in shipped
    assert str(shipped_reference_dir()) not in shipped
    own = build_summary({"A": t}, {}, load_reference(paper_dir)).to_markdown()
    assert f"| paper reference | {paper_dir} |" in own
