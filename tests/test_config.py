"""Config validation: schema + cross-field checks, every error naming case and key."""

import copy
import json
from pathlib import Path

import pytest
import yaml

from flowup.config import (
    ConfigError,
    dem_levels,
    load_config,
    main,
    resolve_cases,
    snapshots,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def cfg():
    return load_config(ROOT / "config" / "cases.yaml")


def test_default_config_resolves_all_six_cases(cfg):
    cases = resolve_cases(cfg)
    assert list(cases) == ["A", "B1", "B2", "C", "D", "D.r"]
    a, b1, b2, c, d, dr = (cases[k] for k in cases)
    assert b1["dem"]["equilibration_multiplier"] > a["dem"]["equilibration_multiplier"]
    assert b2["dem"]["seed"] != b1["dem"]["seed"]
    assert b2["dem"]["equilibration_multiplier"] == b1["dem"]["equilibration_multiplier"]
    assert c["dem"]["radius_scale"] == pytest.approx(2 ** (-1 / 3))
    assert d["dem"]["wall_friction"] > 0 and a["dem"]["wall_friction"] == 0
    assert dr["kind"] == "derived" and dr["parent"] == "D"
    assert a["pore"]["grid_n"] == cfg["profiles"][cfg["profile"]]["grid_n"]
    assert a["pore"]["trim"] == 0.02 and a["pore"]["pad"] == 0.05
    assert a["upscale"]["inset"] == 0.09


def test_snapshot_lists(cfg):
    cases = resolve_cases(cfg)
    snaps = snapshots(cases["A"], cases)
    assert len(snaps) == 19
    assert [s.branch for s in snaps].count("L") == 10
    assert snaps[9].load_kpa == 1000 and snaps[10].branch == "U" and snaps[10].load_kpa == 900
    dr = snapshots(cases["D.r"], cases)
    assert len(dr) == 12
    assert {s.snap for s in dr} >= {"01r1", "05r4", "10r2"}
    assert dem_levels([100, 200, 100])[2].branch == "U"


def test_profile_switch(cfg):
    cfg["profile"] = "paper"
    cases = resolve_cases(cfg)
    assert cases["A"]["pore"]["grid_n"] == 200
    assert cases["A"]["dem"]["box_length"] == pytest.approx(0.01)


def test_case_override_does_not_leak(cfg):
    cfg["cases"]["B1"]["pore"] = {"trim": 0.03}
    cases = resolve_cases(cfg)
    assert cases["B1"]["pore"]["trim"] == 0.03
    assert cases["B2"]["pore"]["trim"] == 0.03  # B2 derives from B1
    assert cases["A"]["pore"]["trim"] == 0.02


def _mutate(cfg, fn):
    bad = copy.deepcopy(cfg)
    fn(bad)
    return bad


BAD = [
    # (id, mutation, fragments the message must contain)
    ("unknown-top", lambda c: c.update(extra=1), ["unknown key 'extra'", "allowed keys"]),
    ("unknown-case-key", lambda c: c["cases"]["A"].update(bogus=1),
     ["case 'A'", "unknown key 'bogus'", "allowed keys", "dem"]),
    ("unknown-dem-key", lambda c: c["cases"]["C"].update(dem={"radius": 1}),
     ["case 'C'", "'dem'", "unknown key 'radius'", "rmin"]),
    ("rmin-negative", lambda c: c["cases"]["A"].update(dem={"rmin": -1.0}),
     ["case 'A'", "dem.rmin"]),
    ("rmin-ge-rmax", lambda c: c["cases"]["B1"]["dem"].update(rmin=4e-4),
     ["case 'B1'", "dem.rmin", "smaller than rmax"]),
    ("porosity-range", lambda c: c["cases"]["A"].update(dem={"initial_porosity": 1.2}),
     ["case 'A'", "dem.initial_porosity"]),
    ("loads-not-rising-then-falling",
     lambda c: c["cases"]["D"]["dem"].update(loads_kpa=[100, 300, 200, 400]),
     ["case 'D'", "dem.loads_kpa", "rise strictly"]),
    ("load-zero", lambda c: c["cases"]["A"].update(dem={"loads_kpa": [0, 100]}),
     ["case 'A'", "dem.loads_kpa[0]"]),
    ("grid-too-small", lambda c: c["cases"]["A"].update(pore={"grid_n": 8}),
     ["case 'A'", "pore.grid_n"]),
    ("profile-grid-too-small", lambda c: c["profiles"]["quick"].update(grid_n=4),
     ["profile 'quick'", "grid_n"]),
    ("trim-pad-inset", lambda c: c["cases"]["A"].update(pore={"trim": 0.2, "pad": 0.2}),
     ["case 'A'", "pore.trim", "2*trim + pad"]),
    ("removal-not-increasing",
     lambda c: c["cases"]["D.r"]["removal"].update(porosity_targets=[0.45, 0.41]),
     ["case 'D.r'", "removal.porosity_targets", "increase"]),
    ("removal-load-missing",
     lambda c: c["cases"]["D.r"]["removal"].update(loads_kpa=[150]),
     ["case 'D.r'", "removal.loads_kpa", "150"]),
    ("derived-parent-missing", lambda c: c["cases"]["D.r"].update(derived_from="Z"),
     ["case 'D.r'", "derived_from", "'Z' is not a case"]),
    ("base-missing", lambda c: c["cases"]["B1"].update(base="Q"),
     ["case 'B1'", "base", "'Q' is not a case"]),
    ("base-cycle", lambda c: c["cases"]["A"].update(base="B2"),
     ["case", "cycle"]),
    ("case-name-injection",
     lambda c: c["cases"].update({"A; shell rm -rf /": {}}),
     ["'A; shell rm -rf /'", "not allowed"]),
    ("case-name-newline", lambda c: c["cases"].update({"A\nB": {}}), ["not allowed"]),
    ("axis-bad", lambda c: c["cases"]["A"].update(flow={"axes": ["w"]}),
     ["case 'A'", "flow.axes[0]", "'w'"]),
    ("viscosity-type", lambda c: c["cases"]["A"].update(flow={"viscosity": "water"}),
     ["case 'A'", "flow.viscosity", "'water'"]),
    ("seed-float", lambda c: c["cases"]["B2"]["dem"].update(seed=1.5),
     ["case 'B2'", "dem.seed"]),
    ("profile-unknown", lambda c: c.update(profile="huge"), ["profile", "'huge'", "quick"]),
    ("removal-on-dem-case",
     lambda c: c["cases"]["A"].update(removal={"loads_kpa": [100], "porosity_targets": [0.4]}),
     ["case 'A'", "removal", "only for derived"]),
    ("derived-needs-removal", lambda c: c["cases"]["D.r"].pop("removal"),
     ["case 'D.r'", "needs 'removal'"]),
    ("dead-ends-enum", lambda c: c["cases"]["A"].update(pore={"dead_ends": "drop"}),
     ["case 'A'", "pore.dead_ends", "'drop'", "keep"]),
    ("wall-friction-negative", lambda c: c["cases"]["D"]["dem"].update(wall_friction=-0.1),
     ["case 'D'", "dem.wall_friction"]),
]


@pytest.mark.parametrize("mutation,fragments", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_config_names_the_culprit(cfg, mutation, fragments):
    with pytest.raises(ConfigError) as err:
        resolve_cases(_mutate(cfg, mutation))
    msg = str(err.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in: {msg}"


def test_many_errors_reported_at_once(cfg):
    def two(c):
        c["cases"]["A"]["bogus"] = 1
        c["cases"]["C"]["dem"]["rmin"] = "small"

    with pytest.raises(ConfigError) as err:
        resolve_cases(_mutate(cfg, two))
    assert "case 'A'" in str(err.value) and "case 'C'" in str(err.value)


def test_validate_cli(tmp_path, cfg, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(cfg))
    assert main([str(good), "--quiet"]) == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_mutate(cfg, lambda c: c["cases"]["A"].update(x=1))))
    assert main([str(bad)]) == 1
    assert "case 'A'" in capsys.readouterr().err
    broken = tmp_path / "broken.yaml"
    broken.write_text("cases: [unclosed")
    assert main([str(broken)]) == 1
    assert "not valid YAML" in capsys.readouterr().err


def test_validate_cli_layers_overlays(tmp_path, capsys):
    """Overlays merge into the first file in order, as with snakemake --configfile; an
    error names every layer."""
    layers = [str(ROOT / "config" / n) for n in ("cases.yaml", "paper.yaml", "converged.yaml")]
    assert main(layers) == 0
    cases = json.loads(capsys.readouterr().out)
    assert cases["A"]["pore"]["grid_n"] == 100 and cases["A"]["flow"]["boundary"] == "cutcell"
    assert main(layers[:2] + ["--quiet"]) == 0
    assert "6 cases OK" in capsys.readouterr().out
    # cutcell on the paper profile without its eq19 formula: refused, every layer named
    cutcell = tmp_path / "cutcell.yaml"
    cutcell.write_text(yaml.safe_dump({"defaults": {"flow": {"boundary": "cutcell"}}}))
    assert main(layers[:2] + [str(cutcell)]) == 1
    err = capsys.readouterr().err
    assert "cases.yaml + " in err and "paper.yaml + " in err and "cutcell.yaml" in err
    assert "eq19" in err


def test_viewable_defaults_from_schema_and_overrides():
    from flowup.config import viewable

    assert viewable({}) == {"dem": True, "pore": True, "flow": True}
    assert viewable({"viewable": {"flow": False}}) == {"dem": True, "pore": True, "flow": False}
    with pytest.raises(ConfigError, match=r"key 'viewable'.*\['stokes'\].*allowed"):
        viewable({"viewable": {"stokes": False}})


def test_richardson_snapshots_must_exist():
    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    cfg["cases"]["B1"]["richardson"] = {"snapshots": ["01", "42"]}
    with pytest.raises(ConfigError, match=r"case 'B1', key 'richardson.snapshots': '42' is not"):
        resolve_cases(cfg)
    cfg["cases"]["B1"]["richardson"] = {"snapshots": ["01"], "ratio": 4}
    cfg["profiles"]["quick"]["grid_n"] = 300
    with pytest.raises(ConfigError, match=r"case 'B1', key 'richardson.ratio'"):
        resolve_cases(cfg)


def test_richardson_fine_grid_given_directly():
    from flowup.config import richardson_grid_n

    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    n = cfg["profiles"]["quick"]["grid_n"]
    cfg["cases"]["B1"]["richardson"] = {"snapshots": ["01"], "grid_n": n + n // 2 + 1}
    assert richardson_grid_n(resolve_cases(cfg)["B1"]) == n + n // 2 + 1  # not 2 n
    cfg["cases"]["B1"]["richardson"]["grid_n"] = n + 1
    with pytest.raises(ConfigError, match=r"case 'B1', key 'richardson.grid_n': fine grid "
                       rf"{n + 1}\^3 is less than 1.25 times pore.grid_n \({n}\)"):
        resolve_cases(cfg)
    cfg["cases"]["B1"]["richardson"]["grid_n"] = 1025
    with pytest.raises(ConfigError, match=r"key 'richardson.grid_n'"):
        resolve_cases(cfg)


def test_richardson_is_per_case_not_inherited():
    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    cases = resolve_cases(cfg)
    assert cases["A"]["richardson"]["snapshots"] == ["01"]
    assert cases["B1"]["richardson"]["snapshots"] == []  # base: A
    assert cases["D.r"]["richardson"]["snapshots"] == []
    assert cases["A"]["richardson"]["ratio"] == 2.0 and cases["A"]["richardson"]["order"] == 1.0


def test_keep_fields_per_case_checked_and_not_inherited():
    from flowup.config import kept_snapshots

    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    cases = resolve_cases(cfg)
    assert kept_snapshots(cases["A"], cases) == ["01"]
    assert kept_snapshots(cases["B1"], cases) == []  # base: A
    assert kept_snapshots(cases["D.r"], cases) == []
    cfg["cases"]["D.r"]["flow"] = {"keep_fields": "all"}
    cases = resolve_cases(cfg)
    assert kept_snapshots(cases["D.r"], cases)[:2] == ["01r1", "01r2"]
    cfg["cases"]["D.r"]["flow"] = {"keep_fields": ["01"]}
    with pytest.raises(ConfigError, match=r"case 'D.r', key 'flow.keep_fields': '01' is not"):
        resolve_cases(cfg)


def test_viewable_profile_defaults_and_top_level_wins():
    from flowup.config import viewable

    cfg = yaml.safe_load((ROOT / "config" / "cases.yaml").read_text())
    assert viewable(cfg)["flow"] is True  # quick
    cfg["profile"] = "paper"
    assert viewable(cfg) == {"dem": True, "pore": True, "flow": False}
    cfg["viewable"] = {"flow": True}
    assert viewable(cfg)["flow"] is True
    cfg["profiles"]["paper"]["viewable"] = {"stokes": True}
    with pytest.raises(ConfigError, match=r"key 'profiles.paper.viewable'.*stokes"):
        viewable(cfg)


def test_snapshot_info_and_the_deprecated_name():
    from flowup import config

    levels = config.dem_levels([100.0, 300.0, 200.0])
    assert levels == [config.SnapshotInfo("01", 1, 100.0, "L"),
                      config.SnapshotInfo("02", 2, 300.0, "L"),
                      config.SnapshotInfo("03", 3, 200.0, "U")]
    with pytest.warns(FutureWarning, match="use flowup.config.SnapshotInfo"):
        assert config.Snapshot is config.SnapshotInfo


def test_run_cases_selects_cases_and_the_dem_they_derive_from(cfg):
    """run_cases keeps the named cases and the DEM case a derived case takes its snapshots
    from (D.r -> D), in the config's order."""
    selected = resolve_cases({**cfg, "run_cases": ["D.r", "C"]})
    assert list(selected) == ["C", "D", "D.r"]
    assert selected["D.r"]["parent"] == "D"
    # the selection changes nothing of the resolved case
    assert selected["C"] == resolve_cases(cfg)["C"]


def test_run_cases_unknown_name_names_the_key(cfg):
    with pytest.raises(ConfigError, match=r"run_cases.*'Z'.*defined: \['A'"):
        resolve_cases({**cfg, "run_cases": ["A", "Z"]})
    with pytest.raises(ConfigError, match="run_cases"):
        resolve_cases({**cfg, "run_cases": []})
