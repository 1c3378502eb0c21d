"""``flowup fit`` command line."""

from __future__ import annotations

import json

import pytest

from flowup.fit import fit_table
from flowup.fit.cli import main
from flowup.fit.io import read_table
from flowup.report.paper import shipped_reference_dir

REF = shipped_reference_dir()


def test_all_cases_human(capsys):
    assert main([str(REF / "paper_upscaling.csv")]) == 0
    out = capsys.readouterr().out
    for case in ("A", "B1", "B2", "C", "D"):
        assert f"\n{case} " in out
    assert "alpha1" in out and "eta0" in out


def test_json_single_case(capsys):
    assert main([str(REF / "paper_upscaling.csv"), "--json", "--case", "B1"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["case"] == "B1"
    # the command prints the library's fit (flowup.fit, checked against Table 2 in
    # test_fit.py) unchanged ...
    fit = fit_table(read_table(REF / "paper_upscaling.csv").query("case == 'B1'")).mean
    assert obj["C1"] == pytest.approx(fit.C1, rel=1e-12)
    assert obj["alpha1"] == pytest.approx(fit.alpha1, rel=1e-12)
    assert obj["alpha2"] == pytest.approx(fit.alpha2, rel=1e-12)
    # ... which is Table 2's B1 row up to the rounding of the tabulated K: measured C1
    # +0.42 %, alpha1 +0.005, alpha2 -0.0025; eta0 exactly
    assert obj["C1"] * 1e3 == pytest.approx(1.294, rel=0.006)
    assert obj["alpha1"] == pytest.approx(7.58, abs=0.007)
    assert obj["alpha2"] == pytest.approx(8.12, abs=0.004)
    assert obj["eta0"] == pytest.approx(0.385648, abs=1e-6)
    for key in ("C1_ci", "alpha1_se", "alpha1_ci", "C2", "alpha2_ci", "n"):
        assert key in obj


def test_json_all_cases(capsys):
    assert main([str(REF / "paper_upscaling.csv"), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert set(obj) == {"A", "B1", "B2", "C", "D"}
    assert obj["B2"]["n"] == 18  # B2 800 L is absent


def test_eta0_and_K0_options(capsys):
    args = [str(REF / "paper_upscaling_removed.csv"), "--json", "--eta0", "0.385318",
            "--K0", "9.3533e-7"]
    assert main(args) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["eta0"] == pytest.approx(0.385318) and obj["C2"] == pytest.approx(9.3533e-7)
    assert obj["normalized_anchored"] is True


def test_errors(capsys, tmp_path):
    assert main([str(REF / "paper_ck_fits.csv")]) == 2
    err = capsys.readouterr().err
    assert "missing column(s)" in err and "porosity" in err
    assert main([str(REF / "paper_upscaling.csv"), "--case", "Z"]) == 2
    assert "no rows for case 'Z'" in capsys.readouterr().err
    p = tmp_path / "x.csv"
    p.write_text("porosity,K11,K22,K33\n0.3,1,1,1\n")
    assert main([str(p)]) == 1
    assert "at least 2" in capsys.readouterr().err
    assert main([str(tmp_path / "missing.csv")]) == 2


def test_a_table_with_one_axis_says_what_its_mean_is(tmp_path, capsys):
    t = read_table(REF / "paper_upscaling.csv").query("case == 'B1'").copy()
    t[["K22", "K33"]] = float("nan")
    t.to_csv(tmp_path / "x_only.csv", index=False)
    assert main([str(tmp_path / "x_only.csv")]) == 0
    assert "K is the mean of K11 only" in capsys.readouterr().out
    assert main([str(tmp_path / "x_only.csv"), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["mean_of"] == ["K11"] and set(obj["components"]) == {"K11"}
    assert obj["alpha1"] == pytest.approx(obj["components"]["K11"]["alpha1"], rel=1e-12)
