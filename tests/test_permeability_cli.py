"""``flowup permeability``: all image formats, inflow and periodic modes, options, errors."""

import json
import re

import numpy as np
import pytest
import tifffile
from test_flow_mac import DUCT

from flowup.dem.snapshot import Snapshot
from flowup.flow.cli import main
from flowup.io import provenance
from flowup.pore import voxel_grid
from flowup.pore.io import write_solid


def _one_sphere():
    """A DEM snapshot of one sphere in a unit box (write_solid records its metadata)."""
    return Snapshot(ids=np.ones(1), positions=np.zeros((1, 3)), radii=np.ones(1),
                    wall_positions=np.array([0.0, 1, 0, 1, 0, 1]), wall_stress=np.zeros(6),
                    target_stress=0.0, load_kpa=0.0, kinetic_energy=0.0,
                    unbalanced_force_ratio=0.0, steps=0, step=0, level=1, attrs={})

def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out


def _json(capsys, *argv):
    code, out = _run(capsys, *argv, "--json")
    assert code == 0, out.err
    return json.loads(out.out)


def _obstacle_duct(n=12):
    """A duct (the domain walls) with a solid block and an isolated bubble in the middle."""
    solid = np.zeros((n, n, n), dtype=np.uint8)
    solid[4:8, 3:7, 3:9] = 1
    solid[5:7, 4:6, 4:6] = 0  # bubble inside the block: not connected to anything
    return solid


def test_duct_along_x_matches_poiseuille(tmp_path, capsys):
    n = 16
    np.save(tmp_path / "duct.npy", np.zeros((n, n, n), dtype=bool))
    out = _json(capsys, tmp_path / "duct.npy", "--axis", "x", "--inset", "0")
    K = np.array(out["K"], dtype=float)  # None -> nan
    # square duct of side n: K = 0.0351443 n^2 (voxel units, mu = 1) when fully developed.
    # Measured +2.72 %: the MAC duct is +1.50 % at 16 cells (docs/flow.md), the rest is the
    # entrance region of the inflow profile inside the averaging box. Pinned to +-0.2 %.
    assert K[0, 0] / (DUCT * n * n) - 1 == pytest.approx(0.0272, abs=0.002)
    assert np.isnan(K[1, 1]) and out["K_diag"][1] is None
    assert set(out["directions"]) == {"x"}
    d = out["directions"]["x"]
    assert d["converged"] is True and d["residual"] < 1e-8 and d["iterations"] > 0
    assert d["seconds"] > 0 and out["peak_memory_mb"] > 0 and out["porosity"] == 1.0


def test_all_four_formats_give_the_same_tensor(tmp_path, capsys):
    solid = _obstacle_duct()
    np.save(tmp_path / "img.npy", solid)
    solid.tofile(tmp_path / "img.raw")
    tifffile.imwrite(tmp_path / "img.tif", solid)
    h = 2e-6
    grid = voxel_grid(np.zeros(3), np.full(3, 12 * h), 12)
    snap = _one_sphere()
    write_solid(tmp_path / "solid_01.h5", solid.astype(bool), grid, snap, 12,
                provenance(case="T"))
    runs = {
        "npy": _json(capsys, tmp_path / "img.npy"),
        "raw": _json(capsys, tmp_path / "img.raw", "--shape", "12,12,12", "--dtype", "uint8"),
        "tif": _json(capsys, tmp_path / "img.tif"),
        "h5": _json(capsys, tmp_path / "solid_01.h5"),
    }
    ref = np.array(runs["npy"]["K"])
    assert ref.shape == (3, 3) and np.all(np.diag(ref) > 0)
    for name, out in runs.items():
        np.testing.assert_array_equal(np.array(out["K"]), ref, err_msg=name)
        assert out["porosity"] == pytest.approx(1 - solid.mean())
        assert set(out["directions"]) == {"x", "y", "z"}
    assert runs["h5"]["image_voxel_size"] == pytest.approx(h)
    # the file's voxel size is informative; K units follow --voxel-size (default 1)
    out = _json(capsys, tmp_path / "solid_01.h5", "--voxel-size", h, "--viscosity", 2.0)
    scaled = ref * h * h / 2.0
    np.testing.assert_allclose(np.array(out["K"]), scaled, rtol=1e-6,
                               atol=1e-9 * np.abs(scaled).max())


def test_preprocessing_switches(tmp_path, capsys):
    np.save(tmp_path / "img.npy", _obstacle_duct())
    base = _json(capsys, tmp_path / "img.npy", "--axis", "z", "--pad", "0.2", "--trim", "0")
    assert base["directions"]["z"]["pad_cells"] == 2
    steps = base["porosity_steps"]["z"]
    assert steps["connected_sample"] < steps["trimmed"]  # the bubble was removed
    raw = _json(capsys, tmp_path / "img.npy", "--axis", "z", "--no-pad", "--no-trim",
                "--no-connectivity")
    assert raw["directions"]["z"]["pad_cells"] == 0
    assert raw["directions"]["z"]["domain_shape"] == [12, 12, 12]
    assert raw["porosity_steps"]["z"]["connected_sample"] == raw["porosity_steps"]["z"]["trimmed"]
    assert raw["K"][2][2] > 0


def test_human_readable_output(tmp_path, capsys):
    np.save(tmp_path / "img.npy", _obstacle_duct())
    code, out = _run(capsys, tmp_path / "img.npy", "--axis", "y", "--quiet")
    assert code == 0
    assert "porosity" in out.out and "y: converged=True" in out.out


def test_periodic_slit(tmp_path, capsys):
    # b = 8 fluid cells between plates (one solid layer, periodic): K_xx = b^3 / (12 (b+1))
    # in the continuum. The discrete answer is known in closed form: the second difference
    # of a parabola is exact, and the reflection ghost (wall half a cell beyond the last
    # fluid centre) shifts it by 1/8, so the mean velocity is b^2/12 + 1/6 instead of
    # b^2/12 and K_xx = b^3 / (12 (b+1)) (1 + 2/b^2), +3.125 % -- checked to 1e-8.
    fluid = np.ones((2, 2, 9), dtype=bool)
    fluid[:, :, 8] = False
    np.save(tmp_path / "slit.npy", ~fluid)
    out = _json(capsys, tmp_path / "slit.npy", "--mode", "periodic")
    K = np.array(out["K"], dtype=float)
    b = 8
    assert K[0, 0] == pytest.approx(b**3 / 12 / (b + 1) * (1 + 2 / b**2), rel=1e-8)
    assert K[1, 1] == pytest.approx(K[0, 0], rel=1e-6)
    assert abs(K[2, 2]) < 1e-6 * K[0, 0]
    assert set(out["directions"]) == {"x", "y", "z"}


@pytest.mark.parametrize(
    ("make", "args", "message"),
    [
        (lambda p: np.save(p / "s.npy", np.ones((6, 6, 6), bool)), ["s.npy"], r"s\.npy.*all solid"),
        (lambda p: np.save(p / "w.npy", _wall()), ["w.npy", "--axis", "x"],
         r"w\.npy, axis x: no fluid path"),
        (lambda p: np.zeros(10, np.uint8).tofile(p / "r.raw"), ["r.raw", "--shape", "2,2,3"],
         r"r\.raw: file has 10 bytes"),
        (lambda p: (p / "bad.npy").write_bytes(b"junk"), ["bad.npy"], r"bad\.npy: cannot read"),
        (lambda p: None, ["missing.tif"], r"missing\.tif: no such file"),
        (lambda p: np.save(p / "flat.npy", np.zeros((4, 4), bool)), ["flat.npy"],
         r"flat\.npy: need a 3D image"),
    ],
)
def test_clear_errors(tmp_path, capsys, make, args, message):
    make(tmp_path)
    code, out = _run(capsys, tmp_path / args[0], *args[1:], "--json")
    assert code == 1 and out.out == ""
    assert out.err.startswith("error: ")
    assert re.search(message, out.err), out.err


def _wall():
    solid = np.zeros((8, 8, 8), dtype=bool)
    solid[4] = True  # a solid wall across x
    return solid


def test_periodic_single_axis_gives_one_column(tmp_path, capsys):
    fluid = np.ones((2, 2, 9), dtype=bool)
    fluid[:, :, 8] = False
    np.save(tmp_path / "slit.npy", ~fluid)
    full = np.array(_json(capsys, tmp_path / "slit.npy", "--mode", "periodic")["K"], float)
    one = _json(capsys, tmp_path / "slit.npy", "--mode", "periodic", "--axis", "y")
    K = np.array(one["K"], dtype=float)
    np.testing.assert_allclose(K[:, 1], full[:, 1], rtol=1e-6, atol=1e-9 * full.max())
    assert np.isnan(K[:, [0, 2]]).all() and set(one["directions"]) == {"y"}
