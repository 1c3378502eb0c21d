"""Richardson estimate of the discretization error of K (flowup.upscale.richardson)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_flow_mac import DUCT, periodic_kappa

from flowup.flow import geometries as geo
from flowup.io import Artifact, ArtifactError, read_artifact
from flowup.upscale.io import (
    read_richardson_table,
    richardson_entry,
    richardson_table,
    write_richardson,
)
from flowup.upscale.richardson import observed_order, richardson


def model(h, k0=2.0, c=0.7, p=1.5):
    return k0 + c * h**p


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0])
def test_exact_for_a_pure_power_law(p):
    hf, r = 0.1, 1.7
    est = richardson(model(r * hf, p=p), model(hf, p=p), r, p)
    assert est.extrapolated == pytest.approx(2.0, rel=1e-13)
    assert est.error_fine == pytest.approx(2.0 - model(hf, p=p), rel=1e-12)
    assert est.relative_error_fine == pytest.approx((2.0 - model(hf, p=p)) / 2.0, rel=1e-12)
    fine, coarse = model(hf, p=p), model(r * hf, p=p)
    assert est.gci_fine == pytest.approx(3 * abs(fine - coarse) / fine / (r**p - 1), rel=1e-12)


def test_elementwise_on_tensors_and_wrong_inputs():
    hf, r = 0.05, 2.0
    k0 = np.array([[1.0, 0.1, 0], [0.1, 2.0, 0], [0, 0, 3.0]])
    est = richardson(k0 + 0.3 * (r * hf), k0 + 0.3 * hf, r, 1.0)
    np.testing.assert_allclose(est.extrapolated, k0, atol=1e-14)
    assert np.isnan(est.relative_error_fine[0, 2])  # zero entry: no relative error
    with pytest.raises(ValueError, match="ratio"):
        richardson(1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="order"):
        richardson(1.0, 1.0, 2.0, 0.0)
    with pytest.raises(ValueError, match="shape"):
        richardson(np.ones(3), np.ones(2), 2.0, 1.0)


@pytest.mark.parametrize("hs", [(1.0, 1.5, 2.25), (1.0, 1.4, 2.1), (1.0, 1.3, 2.3)])
def test_observed_order_recovers_the_power(hs):
    hf, hm, hc = (0.02 * h for h in hs)
    for p in (0.8, 1.0, 2.0):
        got = observed_order(model(hc, p=p), model(hm, p=p), model(hf, p=p), hc / hm, hm / hf)
        assert got == pytest.approx(p, rel=1e-8)


def test_observed_order_undefined_without_differences():
    assert np.isnan(observed_order(1.0, 1.0, 1.0, 2.0, 2.0))


def test_square_duct_mac_second_order_extrapolates_to_the_exact_value():
    """MAC duct permeability (1.5 % high at 16 cells, order 2): two grids and p = 2 give
    the analytic 0.0351443 a^2 to < 0.02 %; three grids observe the order 2."""
    k = {}
    for n in (8, 16, 32):
        k[n] = periodic_kappa(geo.square_duct_periodic(n)) * (n + 1) ** 2 / n**2 / n**2
    est = richardson(k[16], k[32], 2.0, 2.0)
    assert abs(k[16] / DUCT - 1) > 0.014
    assert abs(est.extrapolated / DUCT - 1) < 5e-5  # measured 2.7e-5 (DUCT rounding 1.3e-6)
    # the estimated error of the fine solve is the actual one to within 1.5 % (measured
    # -0.72 %: the higher-order terms at 16-32 cells)
    assert est.error_fine == pytest.approx(DUCT - k[32], rel=0.015)
    assert observed_order(k[8], k[16], k[32], 2.0, 2.0) == pytest.approx(2.0, abs=0.05)


def fake_k(path: Path, h: float, k: float, por: float, converged: bool = True) -> Artifact:
    K = np.diag([k, 1.1 * k, 0.9 * k])
    return Artifact(
        path=path, units={},
        data={"K": K, "K_diag": np.diag(K).copy(), "porosity": np.float64(por)},
        attrs={"snap": "02", "load_kpa": 200.0, "branch": "L", "voxel_size": h,
               "viscosity": 1.0, "all_converged": converged},
    )


def test_entry_table_and_artifact(tmp_path):
    coarse = fake_k(tmp_path / "c.h5", 2e-5, 1.0e-9, 0.40)
    fine = fake_k(tmp_path / "f.h5", 1e-5, 1.1e-9, 0.39, converged=False)
    e = richardson_entry(coarse, fine, order=1.0)
    assert e["ratio"] == pytest.approx(2.0) and not e["converged"]
    np.testing.assert_allclose(e["K_diag"].extrapolated, [1.2e-9, 1.32e-9, 1.08e-9])
    table = richardson_table([e])
    assert table.loc[0, "K11_extrapolated"] == pytest.approx(1.2e-9 * 1e4)  # paper units
    assert table.loc[0, "K11_rel_error_fine"] == pytest.approx(0.1 / 1.2)
    write_richardson(tmp_path / "r.h5", tmp_path / "r.csv", [e])
    art = read_artifact(tmp_path / "r.h5")
    np.testing.assert_allclose(art["02/K_extrapolated"], np.diag([1.2e-9, 1.32e-9, 1.08e-9]))
    assert art.units["02/K_gci_fine"] == "1" and not art.attrs["all_converged"]
    assert (tmp_path / "r.csv").read_text().startswith("snap,load_kpa,branch,ratio,order")
    back = read_richardson_table(tmp_path / "r.csv")
    assert back.loc[0, "snap"] == "02" and back.loc[0, "K11_extrapolated"] == pytest.approx(
        table.loc[0, "K11_extrapolated"], rel=1e-9)
    (tmp_path / "bad.csv").write_text("snap,load_kpa\n02,100\n")
    with pytest.raises(ArtifactError, match=r"bad\.csv: not a Richardson table.*ratio"):
        read_richardson_table(tmp_path / "bad.csv")
    with pytest.raises(ArtifactError, match="missing.csv: Richardson table does not exist"):
        read_richardson_table(tmp_path / "missing.csv")
    with pytest.raises(ValueError, match="not finer"):
        richardson_entry(fine, coarse, 1.0)
