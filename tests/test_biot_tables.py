"""Paper Tables 3 and 4 (Examples 6.1-6.3) reproduced by the study files in config/biot."""

from __future__ import annotations

import pandas as pd
import pytest

from flowup.biot import load_study, metrics
from flowup.data import biot_examples_dir
from flowup.report.paper import shipped_reference_dir

CONFIG = biot_examples_dir()
REF = shipped_reference_dir()


def _run(name: str) -> dict:
    return metrics(load_study(CONFIG / f"{name}.yaml").run())


@pytest.fixture(scope="module")
def table3() -> pd.DataFrame:
    return pd.read_csv(REF / "paper_biot_table3.csv").set_index("alpha_CK")


@pytest.fixture(scope="module")
def table4() -> pd.DataFrame:
    return pd.read_csv(REF / "paper_biot_table4.csv")


# Known deviations in the 6th decimal of eta_min (documented in docs/biot.md, not fudged):
#   alpha_CK = 0: we get 0.345285 (paper 0.345280 -- looks like a typo);
#   alpha_CK = 5: we get 0.345139 (paper 0.345138; ours is 0.34513928, robust to
#                 Picard, implicit porosity update and transmissibility averaging).
ETA_MIN_OURS = {0: 0.345285, 5: 0.345139}


@pytest.mark.parametrize("alpha", [0, 5, 7])
def test_table3(table3, alpha):
    m = _run(f"ex61_ck{alpha}")
    row = table3.loc[alpha]
    assert m["t_at"] == pytest.approx(3.0)
    assert round(m["u_inf_mm"], 6) == pytest.approx(row["u_inf_at_t3"], abs=1e-12)
    assert round(m["p_inf_kpa"], 3) == pytest.approx(row["p_inf_at_t3"], abs=1e-9)
    assert round(m["eta_max"], 6) == pytest.approx(row["eta_max_at_t3"], abs=1e-12)
    assert m["T_eq"] == pytest.approx(row["T_eq"], abs=1e-9)
    eta_min = round(m["eta_min"], 6)
    if alpha in ETA_MIN_OURS:
        assert eta_min == pytest.approx(ETA_MIN_OURS[alpha], abs=1e-12)
        assert abs(eta_min - row["eta_min_at_t3"]) <= 5.0001e-6
    else:
        assert eta_min == pytest.approx(row["eta_min_at_t3"], abs=1e-12)
    assert m["mass_balance_error"] < 1e-12


def test_table4_first_row_is_table3_alpha7(table4, table3):
    r = table4.iloc[0]
    assert r["u_mm"] == table3.loc[7, "u_inf_at_t3"] and r["p_kPa"] == table3.loc[7, "p_inf_at_t3"]


@pytest.mark.parametrize("row,name", [(1, "ex63_soft_eta050"), (2, "ex63_stiff_eta050")])
def test_table4_needs_initial_porosity_05(table4, row, name):
    """Rows lambda1, lambda2 are reproduced only with eta(0) = eta_ref = 0.5."""
    r = table4.iloc[row]
    m = _run(name)
    assert round(m["p_inf_kpa"], 4) == pytest.approx(r["p_kPa"], abs=1e-9)
    assert round(m["eta_min"], 4) == pytest.approx(r["eta_min"], abs=1e-12)
    assert round(m["eta_max"], 4) == pytest.approx(r["eta_max"], abs=1e-12)
    # u agrees to 1 unit in the 6th decimal (ours 1.8829935 / 0.4627919)
    assert abs(m["u_inf_mm"] - r["u_mm"]) < 1.0e-6


@pytest.mark.parametrize("row,name", [(1, "ex63_soft"), (2, "ex63_stiff")])
def test_table4_with_text_porosity_differs(table4, row, name):
    """With eta(0) = 0.35 as the text says, the porosities cannot match the table."""
    r = table4.iloc[row]
    m = _run(name)
    assert 0.33 < m["eta_min"] < 0.35 < m["eta_max"] < 0.36
    assert abs(m["eta_min"] - r["eta_min"]) > 0.1

