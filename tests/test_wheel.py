"""A wheel of flowup, installed into a fresh virtualenv, works from outside the repository.

The package data (schema, LIGGGHTS templates, Biot examples, paper tables) must come from
the installed package through ``importlib.resources`` (``flowup.data``), not from a
repository next to the source: the wheel is built from a copy of ``src/``,
``pyproject.toml`` and ``README.md`` alone, its dependencies are installed by pip from the
configured package index into a new virtualenv, and every command runs in a temporary
directory that holds only the files the test writes there. Each command's output is
compared with the same computation in this (editable) process.

Measured: 53 s on the shared 2-core machine under load (pip install of the dependencies
~35 s of it), so it runs with ``make test``; a failing build or install fails, never skips.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import numpy as np
import pytest

from flowup.biot.solver import metrics
from flowup.biot.study import load_study
from flowup.config import load_config, resolve_cases
from flowup.data import biot_examples_dir
from flowup.dem.deck import deck_params, render_deck
from flowup.flow.cli import main as permeability

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 600) -> str:
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(bin directory of a fresh virtualenv with the wheel installed, an empty work dir,
    environment)."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src-copy"
    src.mkdir()
    shutil.copytree(ROOT / "src", src / "src", ignore=shutil.ignore_patterns(
        "__pycache__", "*.egg-info"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["OMP_NUM_THREADS"] = "1"
    dist = base / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
         cwd=base, env=env)
    (wheel,) = dist.glob("flowup-*.whl")
    target = base / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(target)
    bindir = target / "bin"
    _run([str(bindir / "python"), "-m", "pip", "install", "-q", str(wheel)], cwd=base, env=env)
    work = base / "work"  # outside the repository, and not the copy the wheel came from
    work.mkdir()
    return bindir, work, env


def test_wheel_ships_the_package_data(installed):
    bindir, work, env = installed
    out = _run([str(bindir / "python"), "-c",
                "import json, flowup, flowup.data as d\n"
                "print(json.dumps({'init': flowup.__file__, 'schema': str(d.schema_path()),"
                " 'templates': sorted(p.name for p in d.templates_dir().glob('*.j2')),"
                " 'biot': sorted(p.name for p in d.biot_examples_dir().glob('*.yaml')),"
                " 'paper': sorted(p.name for p in d.paper_dir().glob('*.csv'))}))"],
               cwd=work, env=env)
    got = json.loads(out)
    venv_dir = bindir.parent.resolve()
    assert Path(got["init"]).resolve().is_relative_to(venv_dir)
    assert Path(got["schema"]).resolve().is_relative_to(venv_dir)
    assert Path(got["schema"]).is_file()
    assert got["templates"] == ["common.j2", "level.in.j2", "prepare.in.j2"]
    assert got["biot"] == sorted(p.name for p in (ROOT / "config" / "biot").glob("*.yaml"))
    assert got["paper"] == sorted(p.name for p in (ROOT / "src/flowup/data/paper").glob("*.csv"))


def test_flowup_validate_outside_the_repository(installed):
    bindir, work, env = installed
    shutil.copy2(ROOT / "config" / "cases.yaml", work / "cases.yaml")
    out = _run([str(bindir / "flowup"), "validate", "cases.yaml"], cwd=work, env=env)
    assert json.loads(out) == json.loads(json.dumps(
        resolve_cases(load_config(ROOT / "config" / "cases.yaml")), sort_keys=True))
    # the schema is really consulted: an unknown key is named
    (work / "bad.yaml").write_text(
        (ROOT / "config" / "cases.yaml").read_text() + "\nno_such_key: 1\n")
    proc = subprocess.run([str(bindir / "flowup"), "validate", "bad.yaml"], cwd=work,
                          env=env, capture_output=True, text=True)
    assert proc.returncode == 1 and "unknown key 'no_such_key'" in proc.stderr


def test_flowup_biot_runs_a_shipped_example(installed):
    bindir, work, env = installed
    out = _run([str(bindir / "flowup"), "biot", "ex61_ck7", "--json", "-o", "ex61.h5"],
               cwd=work, env=env)
    got = json.loads(out)
    ref = metrics(load_study(biot_examples_dir() / "ex61_ck7.yaml").run())
    assert got["study"] == "ex61_ck7"
    for key in ("u_inf_mm", "p_inf_kpa", "eta_min", "eta_max", "T_eq"):
        assert got[key] == pytest.approx(ref[key], rel=1e-12), key
    # paper Table 3, alpha_CK = 7: 0.9784 mm and 625.0 kPa at t = 3 (printed to 4 digits)
    assert got["u_inf_mm"] == pytest.approx(0.9784, abs=5e-5)
    assert got["p_inf_kpa"] == pytest.approx(625.0, abs=0.05)
    assert (work / "ex61.h5").is_file()


def test_flowup_permeability_and_a_deck_outside_the_repository(installed):
    bindir, work, env = installed
    n = 12
    np.save(work / "duct.npy", np.zeros((n, n, n), dtype=bool))
    out = json.loads(_run([str(bindir / "flowup"), "permeability", "duct.npy", "--axis", "x",
                           "--inset", "0", "--json"], cwd=work, env=env))
    here = work.parent / "here"
    here.mkdir()
    np.save(here / "duct.npy", np.zeros((n, n, n), dtype=bool))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert permeability([str(here / "duct.npy"), "--axis", "x", "--inset", "0",
                             "--json", "--quiet"]) == 0
    ref = json.loads(buf.getvalue())
    # same solve, same code: equal to the solver tolerance (1e-8 relative residual)
    assert out["K"][0][0] == pytest.approx(ref["K"][0][0], rel=1e-6)
    # square duct of side n, fully developed: K = 0.0351443 n^2 (voxel units); the MAC
    # duct and the entrance region put the 12-cell value a few per cent above it
    assert out["K"][0][0] / (0.0351443 * n * n) == pytest.approx(1.0, abs=0.06)
    # a LIGGGHTS deck rendered from the installed templates equals the editable one
    shutil.copy2(ROOT / "config" / "cases.yaml", work / "cases.yaml")
    script = (
        "import numpy as np\n"
        "from flowup.config import load_config, resolve_cases\n"
        "from flowup.dem.deck import deck_params, render_deck\n"
        "dem = resolve_cases(load_config('cases.yaml'))['A']['dem']\n"
        "L = dem['box_length']\n"
        "p = deck_params(dem, 'prepare', 5e4, np.zeros(3), np.full(3, L), L * L, 'A', '0')\n"
        "print(render_deck('prepare.in.j2', p), end='')\n"
    )
    deck = _run([str(bindir / "python"), "-c", script], cwd=work, env=env)

    dem = resolve_cases(load_config(ROOT / "config" / "cases.yaml"))["A"]["dem"]
    length = dem["box_length"]
    prm = deck_params(dem, "prepare", 5e4, np.zeros(3), np.full(3, length), length * length,
                      "A", "0")
    assert deck == render_deck("prepare.in.j2", prm)
    assert "timestep" in deck and "{{" not in deck
