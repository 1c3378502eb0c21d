"""Biot study files, the table permeability model, HDF5 output and ``flowup biot``."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from flowup.biot import (
    BiotParameters,
    CarmanKozenyPermeability,
    StudyError,
    TablePermeability,
    load_study,
    metrics,
    simulate,
)
from flowup.biot.cli import main
from flowup.biot.io import read_metrics, read_result, write_metrics, write_result
from flowup.biot.study import example_names
from flowup.data import biot_examples_dir
from flowup.fit import PermeabilityExtrapolationWarning, PermeabilityTable
from flowup.fit.io import build_table, write_table
from flowup.io import ArtifactError

CONFIG = biot_examples_dir()

BASE = {
    "length": 1.0, "M": 20, "tau": 0.01, "t_end": 0.5, "lambda": 2.8846e7, "mu": 1.9231e7,
    "alpha": 1.0, "c0": 1e-6, "mu_f": 1e-3, "kappa0": 1e-9, "eta0": 0.35,
    "source": {"x0": 0.2, "x1": 0.4, "rate": 10.0, "t_off": 0.3},
    "permeability": {"model": "carman_kozeny", "exponent": 7},
}


def _with(**changes):
    d = json.loads(json.dumps(BASE))
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


@pytest.mark.parametrize("path", sorted(CONFIG.glob("*.yaml")), ids=lambda p: p.name)
def test_config_files_are_valid(path):
    st = load_study(path)
    assert st.params.n_steps == 1000 and st.params.n_cells == 50
    assert st.name == path.stem
    assert 3.0 in st.store_times


def test_load_from_mapping_and_defaults():
    st = load_study(BASE)
    assert isinstance(st.permeability, CarmanKozenyPermeability)
    assert st.permeability.eta_ref == 0.35  # defaults to eta0
    assert st.picard.enabled is False and st.params.p_eq_tol == 1.0
    assert st.params == BiotParameters(length=1.0, n_cells=20, tau=0.01, t_end=0.5,
                                       source=st.params.source)


def test_yaml11_string_numbers_accepted(tmp_path):
    text = yaml.safe_dump(BASE).replace("1.0e-06", "1e-6")
    p = tmp_path / "s.yaml"
    p.write_text(text + "picard: {enabled: true, tol: 1e-10}\n")
    st = load_study(p)
    assert st.params.c0 == 1e-6 and st.picard.tol == 1e-10


@pytest.mark.parametrize(
    "changes,match",
    [
        ({"lambada": 1.0}, "unknown key.*'lambada'"),
        ({"M": None}, r"missing required key\(s\) \['M'\]"),
        ({"tau": "fast"}, "key 'tau': expected pos"),
        ({"tau": -0.1}, "key 'tau': must be positive"),
        ({"eta0": 1.5}, "key 'eta0': must be a porosity"),
        ({"M": 2.5}, "key 'M': expected int"),
        ({"source": {"x0": 0.2, "x1": 0.4, "rate": 1.0, "toff": 1}}, r"source\.toff"),
        ({"source": {"x0": 0.2, "rate": 1.0}}, r"source\.x1"),
        ({"source": {"x0": 0.2, "x1": 2.0, "rate": 1.0}}, "source interval"),
        ({"permeability": {"model": "kozeny"}}, "permeability.model"),
        ({"permeability": {"model": "carman_kozeny"}}, "permeability.exponent"),
        ({"permeability": {"model": "constant", "exponent": 3}}, "permeability.exponent"),
        ({"permeability": {"model": "table"}}, "permeability.table"),
        ({"picard": {"enabled": "yes"}}, "picard.enabled"),
        ({"t_end": 0.505}, "not a multiple of tau"),
        ({"output": {"times": [0.2, 9.0]}}, "output.times"),
        ({"output": {"every": 0}}, "output.every"),
    ],
)
def test_validation_errors_name_the_key(changes, match):
    with pytest.raises(StudyError, match=match):
        load_study(_with(**changes))


def test_file_errors(tmp_path):
    with pytest.raises(StudyError, match="cannot read"):
        load_study(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("length: [1,\n")
    with pytest.raises(StudyError, match="bad.yaml: not valid YAML"):
        load_study(bad)
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(StudyError, match="mapping"):
        load_study(lst)


def _fit_table(tmp_path: Path) -> Path:
    """A fit-stage table (SI) whose kappa = K * mu_f is 1e-9 (eta/0.35)^7 m^2."""
    recs = []
    for i, eta in enumerate(np.linspace(0.345, 0.352, 8)):
        K = 1e-9 * (eta / 0.35) ** 7 / 1e-3
        recs.append({"load_kpa": 100 * (i + 1), "branch": "L", "porosity": eta,
                     "K": np.eye(3) * K, "converged": True})
    csv, _ = write_table(build_table(recs), tmp_path / "table.csv", tmp_path / "table.h5")
    return csv


def test_table_permeability_matches_carman_kozeny(tmp_path):
    _fit_table(tmp_path)
    # relative table paths resolve against the YAML file's directory
    study_file = tmp_path / "study.yaml"
    study_file.write_text(yaml.safe_dump(_with(permeability={"model": "table",
                                                             "table": "table.csv"})))
    st = load_study(study_file)
    assert isinstance(st.permeability, TablePermeability)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # porosity stays inside the table: no warning
        res_tab = st.run()
    res_ck = simulate(st.params, CarmanKozenyPermeability(1e-9, 7, 0.35))
    # the table samples that law every 0.001 in porosity: PCHIP's interpolation error
    # (measured 6e-10 in p) is all that separates the two
    np.testing.assert_allclose(res_tab.p[-1], res_ck.p[-1], rtol=1e-8)


def test_table_permeability_extrapolation_warns_once(tmp_path):
    _fit_table(tmp_path)
    tab = PermeabilityTable.from_csv(tmp_path / "table.csv", extrapolation="clamp")
    narrow = PermeabilityTable.from_data(tab.porosity[3:5], tab.K[3:5])
    perm = TablePermeability(narrow, viscosity=1e-3)
    params = load_study(BASE).params
    with pytest.warns(PermeabilityExtrapolationWarning, match="in .* of 50 steps") as rec:
        res = simulate(params, perm)
    assert len(rec) == 1
    assert metrics(res)["extrapolated_steps"] > 0


def test_relative_table_and_paper_units(tmp_path):
    csv = tmp_path / "paper.csv"
    csv.write_text("porosity,K11_e7,K22_e7,K33_e7\n0.34,8.0,8.0,8.0\n0.36,9.0,9.0,9.0\n")
    tab = PermeabilityTable.from_csv(csv)
    rel = TablePermeability(tab, relative=True, kappa0=2e-9, eta_ref=0.36)
    assert rel(np.array([0.36]))[0] == pytest.approx(2e-9)
    paper = TablePermeability(tab, units="paper")
    # 9e-7 cm^2/(Pa s) for a 1 cm box and 1 Pa s -> kappa = 9e-11 m^2
    assert paper(np.array([0.36]))[0] == pytest.approx(9e-11)
    with pytest.raises(ValueError, match="kappa0"):
        TablePermeability(tab, relative=True)


def test_write_result_units_and_metrics(tmp_path):
    st = load_study(_with(output={"every": 10, "times": [0.2, 0.3]}))
    res = st.run()
    path = write_result(res, tmp_path / "out.h5", study=st.config)
    back = read_result(path)
    u = back.units
    assert u["u"] == "m" and u["p"] == "Pa" and u["eta"] == "1" and u["kappa"] == "m^2"
    assert u["metrics/u_inf_mm"] == "mm"
    np.testing.assert_allclose(back.times, [0, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert back.p.shape == (6, 20) and back.u.shape == (6, 21) and back.q.shape == (6, 21)
    np.testing.assert_array_equal(back.p, res.p)
    assert back.metrics["p_inf_kpa"] == pytest.approx(metrics(res)["p_inf_kpa"])
    assert json.loads(back.attrs["parameters"])["n_cells"] == 20
    assert back.attrs["flowup_version"]
    assert back.index_at(0.26) == 3


def test_metrics_round_trip_and_errors(tmp_path):
    st = load_study(_with(output={"times": [0.2]}))
    res = st.run()
    path = write_metrics(res, tmp_path / "m.json", name="mine")
    back = read_metrics(path)
    m = metrics(res)
    assert back.study == "mine" and back.p_inf_kpa == m["p_inf_kpa"]
    assert back.lambda_Pa == st.params.lame_lambda and back.mu_Pa == st.params.lame_mu
    assert np.isnan(back.alpha_ck) or back.alpha_ck == res.permeability.get("exponent")
    data = json.loads(path.read_text())
    del data["u_inf_mm"]
    path.write_text(json.dumps(data))
    with pytest.raises(ArtifactError, match=r"m.json.*u_inf_mm"):
        read_metrics(path)
    with pytest.raises(ArtifactError, match="nothere.h5"):
        read_result(tmp_path / "nothere.h5")


def test_example_names_are_the_shipped_studies():
    names = example_names()
    assert {"ex61_ck0", "ex61_ck5", "ex61_ck7", "ex63_soft", "ex63_stiff"} <= set(names)
    assert names == sorted(names)
    for name in names:
        assert load_study(biot_examples_dir() / f"{name}.yaml").name == name


def test_cli_json_and_output(tmp_path, capsys):
    study = tmp_path / "s.yaml"
    study.write_text(yaml.safe_dump(_with(output={"times": [0.2]})))
    out = tmp_path / "res" / "biot.h5"
    assert main([str(study), "--json", "--output", str(out)]) == 0
    obj = json.loads(capsys.readouterr().out)
    for key in ("u_inf_mm", "p_inf_kpa", "eta_min", "eta_max", "T_eq"):
        assert key in obj
    assert obj["t_at"] == pytest.approx(0.3)
    assert out.exists()
    assert main([str(study)]) == 0
    assert "||p||_inf" in capsys.readouterr().out


def test_cli_reports_study_errors(tmp_path, capsys):
    study = tmp_path / "s.yaml"
    study.write_text(yaml.safe_dump(_with(mu=-1.0)))
    assert main([str(study)]) == 2
    assert "key 'mu': must be positive" in capsys.readouterr().err


def test_write_metrics_json(tmp_path):
    st = load_study(BASE)
    res = st.run()
    path = write_metrics(res, tmp_path / "m" / "metrics.json", name=st.name)
    obj = json.loads(path.read_text())
    assert obj["study"] == "study" and obj["alpha_ck"] == 7.0
    assert obj["p_inf_kpa"] == pytest.approx(metrics(res)["p_inf_kpa"])
    assert obj["lambda_Pa"] == 2.8846e7 and "provenance" in obj
