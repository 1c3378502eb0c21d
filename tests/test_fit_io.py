"""Fit-stage I/O: table building, CSV/HDF5 round trips, fit artifacts, unit conversion."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from flowup.fit import fit_table, from_paper_units, to_paper_units
from flowup.fit.io import (
    TABLE_COLUMNS,
    TableError,
    build_table,
    normalize_columns,
    read_table,
    write_fit,
    write_table,
)
from flowup.io import provenance, read_artifact


def _records():
    rng = np.random.default_rng(3)
    recs = []
    for i, (load, br) in enumerate([(100, "L"), (500, "L"), (1000, "L"), (500, "U"),
                                    (100, "U")]):
        eta = 0.385 - 1.5e-5 * load + (0.001 if br == "U" else 0.0)
        K = np.diag([1.0, 1.02, 0.98]) * 1e-3 * eta**7 + rng.normal(0, 1e-12, (3, 3))
        recs.append({"load_kpa": load, "branch": br, "porosity": eta, "K": K,
                     "converged": [True, True, i != 3], "case": "A", "snap": f"{i:02d}"})
    return recs


def test_build_table_columns_and_flags():
    recs = _records()
    before = [dict(r) for r in recs]
    df = build_table(recs)
    assert list(df.columns) == list(TABLE_COLUMNS)
    assert df["converged"].tolist() == [True, True, True, False, True]
    assert not df["converged_z"].iloc[3] and df["converged_x"].iloc[3]
    assert df["K22"].iloc[0] == pytest.approx(recs[0]["K"][1, 1])
    assert df["K12"].iloc[0] == pytest.approx(recs[0]["K"][0, 1])
    assert (df["removal_set"] == 0).all()
    assert [r["snap"] for r in recs] == [r["snap"] for r in before]
    diag = build_table([{"load_kpa": 1, "branch": "L", "porosity": 0.3, "K": [1, 2, 3],
                         "converged": True, "removal_set": 2}])
    assert np.isnan(diag["K12"].iloc[0]) and diag["removal_set"].iloc[0] == 2
    whole = build_table([{"load_kpa": 1, "branch": "L", "porosity": 0.3, "K": [1, 2, 3],
                          "converged": True, "porosity_rule_I": 0.33}])
    cols = list(whole.columns)
    assert cols[cols.index("porosity") + 1] == "porosity_rule_I"
    assert whole["porosity_rule_I"].iloc[0] == 0.33


def test_build_table_errors():
    with pytest.raises(TableError, match="record 0: missing"):
        build_table([{"load_kpa": 1}])
    with pytest.raises(TableError, match="branch"):
        build_table([{"load_kpa": 1, "branch": "X", "porosity": 0.3, "K": np.eye(3),
                      "converged": True}])
    with pytest.raises(TableError, match="3x3"):
        build_table([{"load_kpa": 1, "branch": "L", "porosity": 0.3, "K": np.eye(2),
                      "converged": True}])


def test_write_and_read_table(tmp_path):
    df = build_table(_records())
    csv, h5 = write_table(df, tmp_path / "t" / "table.csv", tmp_path / "t" / "table.h5",
                          provenance(case="A"))
    back_csv = read_table(csv)
    back_h5 = read_table(h5)
    for back in (back_csv, back_h5):
        np.testing.assert_allclose(back["porosity"], df["porosity"], rtol=1e-9)
        np.testing.assert_allclose(back["K33"], df["K33"], rtol=1e-9)
        assert list(back["branch"]) == list(df["branch"])
    art = read_artifact(h5)
    assert art.units["K"] == "m^2/(Pa s)" and art["K"].shape == (5, 3, 3)
    assert art.units["table/load_kpa"] == "kPa"
    assert art.attrs["case"] == "A"
    assert list(tmp_path.joinpath("t").glob(".*tmp*")) == []
    # the fit drops the non-converged row
    fits = fit_table(back_h5)
    assert fits.n_rows == 4 and fits.n_excluded == 1


def test_write_fit(tmp_path):
    df = build_table(_records())
    fits = fit_table(df)
    j, h = write_fit(fits, tmp_path / "ck_fit.json", tmp_path / "ck_fit.h5", provenance(case="A"))
    data = json.loads(j.read_text())
    assert data["alpha1"] == pytest.approx(fits.mean.alpha1)
    assert data["C2"] == pytest.approx(fits.mean.C2)
    assert data["units"] == "m^2/(Pa s)" and data["provenance"]["case"] == "A"
    assert set(data["components"]) == {"K11", "K22", "K33"}
    art = read_artifact(h)
    assert art["mean/raw/exponent"] == pytest.approx(fits.mean.alpha1)
    assert art.units["mean/raw/prefactor"] == "m^2/(Pa s)"
    assert bool(art["mean/normalized/anchored"]) is True
    assert art.attrs["eta0"] == pytest.approx(fits.mean.eta0)
    assert "branches/L/raw/exponent" in art.data


def test_normalize_paper_columns():
    raw = pd.DataFrame({"case": ["A"], "load_kPa": [100], "phase": ["L"],
                        "porosity": [0.385], "K11_e7": [9.75], "K22_e7": [9.48],
                        "K33_e7": [9.30]})
    df = normalize_columns(raw)
    assert {"load_kpa", "branch", "K11", "K22", "K33"} <= set(df.columns)
    assert df["K11"].iloc[0] == pytest.approx(9.75e-7)
    assert "K11_e7" in raw.columns  # input untouched


def test_read_table_missing_file(tmp_path):
    with pytest.raises(TableError, match="does not exist"):
        read_table(tmp_path / "nope.csv")


def test_paper_unit_conversion():
    # 1 cm box with mu = 1 Pa s: only the m^2 -> cm^2 factor
    assert to_paper_units(1e-11, 0.01, 1.0) == pytest.approx(1e-7)
    # a 2 mm box with water: K scales with L^2 and with viscosity
    K_si = 3.0e-9
    kp = to_paper_units(K_si, 2e-3, 1e-3)
    assert kp == pytest.approx(K_si * 25 * 1e-3 * 1e4)
    assert from_paper_units(kp, 2e-3, 1e-3) == pytest.approx(K_si)
    with pytest.raises(ValueError):
        to_paper_units(1.0, 0.0, 1.0)


def test_read_fit_round_trip(tmp_path):
    from flowup.fit.io import read_fit

    df = build_table(_records())
    fits = fit_table(df)
    js, _ = write_fit(fits, tmp_path / "ck_fit.json", tmp_path / "ck_fit.h5",
                      provenance(case="A"))
    back = read_fit(js)
    assert back.units == "m^2/(Pa s)" and back.provenance["case"] == "A"
    assert back.fits.n_rows == fits.n_rows and back.fits.n_excluded == fits.n_excluded
    assert back.mean.raw == fits.mean.raw and back.mean.normalized == fits.mean.normalized
    assert back.mean.eta0 == fits.mean.eta0 and back.mean.K0 == fits.mean.K0
    assert dict(back.fits.components) == dict(fits.components)
    assert back.fits.reference == fits.reference
    grid = np.linspace(0.37, 0.39, 4)
    for a, b in zip(back.mean.raw.mean_band(grid), fits.mean.raw.mean_band(grid), strict=True):
        np.testing.assert_array_equal(a, b)


def test_read_fit_errors_name_the_file(tmp_path):
    from flowup.fit.io import read_fit
    from flowup.io import ArtifactError

    with pytest.raises(ArtifactError, match="nothere.json: fit does not exist"):
        read_fit(tmp_path / "nothere.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ArtifactError, match="bad.json"):
        read_fit(bad)
    bad.write_text(json.dumps({"C1": 1.0}))
    with pytest.raises(ArtifactError, match="bad.json.*missing key"):
        read_fit(bad)


def test_boundary_and_conventions_are_the_last_text_columns(tmp_path):
    """The flow boundary and the conventions of each row's K, last, survive the CSV."""
    from flowup.fit.io import read_fit_table

    recs = [{**r, "boundary": "cutcell", "conventions": "as-printed"} for r in _records()]
    df = build_table(recs)
    assert list(df.columns) == [*TABLE_COLUMNS, "boundary", "conventions"]
    csv, _ = write_table(df, tmp_path / "t.csv", tmp_path / "t.h5", provenance())
    back = read_fit_table(csv)
    assert back["boundary"].tolist() == ["cutcell"] * len(recs)
    assert list(back.columns) == list(df.columns)


def test_read_fit_table_round_trip(tmp_path):
    from flowup.fit.io import read_fit_table

    df = build_table(_records())
    csv, _ = write_table(df, tmp_path / "t.csv", tmp_path / "t.h5", provenance())
    back = read_fit_table(csv)
    assert list(back.columns) == list(df.columns)
    assert back["snap"].tolist() == df["snap"].tolist()  # "00", not 0
    assert back["converged"].tolist() == df["converged"].tolist()
    np.testing.assert_allclose(back["K11"], df["K11"], rtol=1e-9)
    pd.DataFrame({"porosity": [0.3]}).to_csv(tmp_path / "other.csv", index=False)
    with pytest.raises(TableError, match="other.csv.*missing column"):
        read_fit_table(tmp_path / "other.csv")
    with pytest.raises(TableError, match="none.csv: fit-stage table does not exist"):
        read_fit_table(tmp_path / "none.csv")


def test_fit_of_a_case_solved_along_x_only(tmp_path):
    """flow.axes: [x]: the mean fit is of K11 (labelled by mean_of), the reference and
    its anchor use K11 only, and the artifact round-trips; with no axis: a clear error."""
    from flowup.fit.io import read_fit

    df = build_table(_records())
    df[["K22", "K33"]] = np.nan
    fits = fit_table(df)
    assert fits.mean_of == ("K11",) and set(fits.components) == {"K11"}
    assert fits.mean.raw == fits.components["K11"].raw
    assert fits.mean.K0 == pytest.approx(fits.reference.K_diag[0])
    # the same as a three-axis table whose three entries are K11
    same = df.copy()
    same["K22"] = same["K33"] = same["K11"]
    three = fit_table(same)
    assert three.mean_of == ("K11", "K22", "K33")
    assert three.mean.alpha1 == pytest.approx(fits.mean.alpha1, rel=1e-12)
    assert three.mean.C2 == pytest.approx(fits.mean.C2, rel=1e-12)
    js, h5 = write_fit(fits, tmp_path / "ck_fit.json", tmp_path / "ck_fit.h5",
                       provenance(case="A"))
    back = read_fit(js)
    assert back.fits.mean_of == ("K11",) and back.mean.raw == fits.mean.raw
    assert np.isnan(back.fits.reference.K_diag[1])
    assert read_artifact(h5).attrs["mean_of"] == "K11"
    df["K11"] = np.nan
    with pytest.raises(ValueError, match=r"case A: no axis was solved"):
        fit_table(df)
