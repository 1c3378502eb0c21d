"""``flowup permeability SPHERES --grid N``: CSV and DEM snapshot input, both boundaries."""

import json

import numpy as np
import pytest

from flowup.dem.snapshot import Snapshot, write_snapshot
from flowup.flow.cli import main
from flowup.io import provenance

ZH_SC_0216 = 7.442  # Zick & Homsy (1982) Table 2, simple cubic, c = 0.216


def _json(capsys, *argv):
    code = main([str(a) for a in argv] + ["--json", "--quiet"])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def _error(capsys, *argv):
    code = main([str(a) for a in argv])
    assert code == 1
    return capsys.readouterr().err


def _csv(path, rows):
    path.write_text("x,y,z,r\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return path


def test_csv_simple_cubic_periodic_matches_zick_homsy(tmp_path, capsys):
    """Unit cell 2e-3 (any length unit): K in unit^2 per viscosity; subvoxel within
    1.5 % of Zick & Homsy at 16 cells per period (measured +0.9 %), staircase -3.2 %,
    cutcell +0.26 % (docs/flow.md)."""
    L = 2e-3
    a = (3 * 0.216 / (4 * np.pi)) ** (1 / 3) * L
    f = _csv(tmp_path / "sc.csv", [(L / 2, L / 2, L / 2, a)])
    exact = L**3 / (6 * np.pi * a * ZH_SC_0216)
    ks = {}
    for b in ("staircase", "subvoxel", "cutcell"):
        out = _json(capsys, f, "--grid", 16, "--box", f"0,0,0,{L},{L},{L}", "--mode",
                    "periodic", "--axis", "x", "--boundary", b)
        assert out["boundary"] == b and out["n_spheres"] == 1 and out["shape"] == [16] * 3
        assert out["voxel_size"] == pytest.approx(L / 16)
        ks[b] = out["K"][0][0]
    assert ks["subvoxel"] / exact - 1 == pytest.approx(0.009, abs=0.005)
    assert abs(ks["subvoxel"] / exact - 1) < abs(ks["staircase"] / exact - 1)
    assert ks["cutcell"] / exact - 1 == pytest.approx(0.0026, abs=0.003)


def test_periodic_spheres_wrap_around_the_faces(tmp_path, capsys):
    """The sphere at a corner of the cell (wrapped into 8 pieces) is the same array."""
    a = 0.35
    centre = _csv(tmp_path / "c.csv", [(0.5, 0.5, 0.5, a)])
    corner = _csv(tmp_path / "k.csv", [(0.0, 1.0, 0.0, a)])
    args = ["--grid", 12, "--box", "0,0,0,1,1,1", "--mode", "periodic", "--axis", "y",
            "--boundary", "subvoxel"]
    k1 = _json(capsys, centre, *args)["K"][1][1]
    k2 = _json(capsys, corner, *args)["K"][1][1]
    assert k2 == pytest.approx(k1, rel=1e-6)


def test_snapshot_gives_the_box_and_matches_csv(tmp_path, capsys):
    rng = np.random.default_rng(2)
    n = 30
    pos = rng.uniform(0.1e-3, 0.9e-3, (n, 3))
    rad = rng.uniform(0.08e-3, 0.12e-3, n)
    walls = np.array([0, 1e-3, 0, 1e-3, 0, 1e-3])
    snap = Snapshot(np.arange(n), pos, rad, walls, np.zeros(6), 0.0, 0.0, 0.0, 0.0, 0, 0,
                    0, {"branch": "loading"})
    h5 = tmp_path / "snap_01.h5"
    write_snapshot(h5, snap, provenance(case="T"))
    csv = _csv(tmp_path / "s.csv", np.column_stack([pos, rad]).tolist())
    args = ["--grid", 16, "--axis", "z", "--boundary", "subvoxel"]
    a = _json(capsys, h5, *args)
    b = _json(capsys, csv, *args, "--box", "0,0,0,1e-3,1e-3,1e-3")
    assert a["box"] == [[0, 0, 0], [1e-3, 1e-3, 1e-3]]
    assert a["K"][2][2] == pytest.approx(b["K"][2][2], rel=1e-9)
    assert a["K"][2][2] > 0 and a["input"] == "spheres"
    # cutcell: its own pressure mask in the solve and in the upscaling
    c = _json(capsys, h5, "--grid", 16, "--axis", "z", "--boundary", "cutcell")
    assert c["boundary"] == "cutcell"
    assert c["K"][2][2] / a["K"][2][2] == pytest.approx(1.02, abs=0.03)  # measured 1.020


@pytest.mark.parametrize("rows,extra,message", [
    (None, [], "missing column(s) z"),
    ([(0.5, 0.5, 0.5, 0.0)], [], "radius 0.0"),
    ([(0.5, 0.5, 1.5, 0.2)], [], "outside the box"),
    ([(0.5, 0.5, 0.5, 2.0)], ["--mode", "periodic"], "no fluid"),
    ([(0.5, 0.5, 0.5, 0.2)], ["--box", "0,0,0,1,1"], "six numbers"),
])
def test_bad_sphere_input_is_a_clear_error(tmp_path, capsys, rows, extra, message):
    f = tmp_path / "s.csv"
    if rows is None:
        f.write_text("x,y,r\n1,2,3\n")
    else:
        _csv(f, rows)
    box = [] if "--box" in extra else ["--box", "0,0,0,1,1,1"]
    err = _error(capsys, f, "--grid", 8, *box, *extra)
    assert message in err and ("--box" in extra or str(f) in err)


def test_csv_needs_a_box_and_images_cannot_be_subvoxel(tmp_path, capsys):
    f = _csv(tmp_path / "s.csv", [(0.5, 0.5, 0.5, 0.2)])
    assert "needs --box" in _error(capsys, f, "--grid", 8)
    np.save(tmp_path / "img.npy", np.zeros((6, 6, 6), dtype=bool))
    assert "need sphere input" in _error(capsys, tmp_path / "img.npy", "--boundary",
                                         "subvoxel")
