"""The pore -> flow -> upscale rules through Snakemake, on synthetic DEM snapshots.

No LIGGGHTS: the snapshots are written directly into ``results/{case}/dem/`` of a copy of
the workflow; Snakemake runs the real scripts of the pore, flow and upscale rules.
"""

import json

import numpy as np
import pytest
from _wfutil import copy_workflow, snakemake, tiny_config

from flowup.dem.snapshot import Snapshot, write_snapshot
from flowup.io import provenance, read_artifact

pytestmark = pytest.mark.integration


def _snapshot(path, seed, load, branch, height=0.96):
    rng = np.random.default_rng(seed)
    L = 2.0e-3
    box_hi = np.array([L, L, height * L])
    n = 150
    radii = 1.2e-4 * 2.0 ** rng.random(n)
    pos = rng.random((n, 3)) * box_hi
    walls = np.column_stack([np.zeros(3), box_hi]).reshape(-1)
    snap = Snapshot(
        ids=np.arange(1, n + 1), positions=pos, radii=radii, wall_positions=walls,
        wall_stress=np.zeros(6), target_stress=load * 1e3, load_kpa=float(load),
        kinetic_energy=0.0, unbalanced_force_ratio=0.0, steps=1, step=1, level=1,
        attrs={"branch": branch, "removal_set": 0, "snap": "01"},
    )
    write_snapshot(path, snap, provenance(case="A"))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    work = tmp_path_factory.mktemp("wf")
    cfg = tiny_config(loads=(100, 200, 100), grid_n=20, box_length=2.0e-3,
                      axes=("x", "y", "z"))
    # A also runs the conventions comparison on a grid of its own (16^3: its own rule-I grid)
    cfg["cases"] = {"A": {"flow": {"axes": ["x", "y", "z"]},
                          "comparison": {"snapshots": ["01"], "grid_n": 16}},
                    "N": {"base": "A", "flow": {"tolerance": 1e-30, "axes": ["x"]}},
                    "S": {"base": "A", "flow": {"boundary": "subvoxel", "axes": ["x"]}},
                    "C": {"base": "A", "flow": {"boundary": "cutcell", "axes": ["x"]}}}
    copy_workflow(work, cfg)
    for case in ("A", "N", "S", "C"):
        (work / "results" / case / "dem").mkdir(parents=True)
        _snapshot(work / "results" / case / "dem" / "snap_01.h5", 1, 100, "L")
    snakemake(work, "results/A/upscale/K_01.h5", "results/N/upscale/K_01.h5",
              "results/S/upscale/K_01.h5", "results/C/upscale/K_01.h5",
              "results/A/comparison/table.csv")
    return work


def test_chain_produces_K_with_provenance(run):
    art = read_artifact(run / "results/A/upscale/K_01.h5")
    K, diag = art["K"], art["K_diag"]
    assert K.shape == (3, 3) and np.all(np.isfinite(K)) and np.all(diag > 0)
    assert art.units["K"] == "m^2/(Pa s)" and art.units["K_paper"] == "cm^2/(Pa s)"
    assert art["converged"].all() and art["solved"].all()
    assert art.attrs["load_kpa"] == 100.0 and art.attrs["branch"] == "L"
    assert art.attrs["snap"] == "01" and art.attrs["axes"] == "xyz"
    assert json.loads(art.attrs["wildcards"]) == {"case": "A", "chain": "", "snap": "01"}
    fluid = read_artifact(run / "results/A/pore/fluid_01_x.h5")
    assert float(art["porosity"]) == pytest.approx(float(fluid["porosity/trimmed"]))
    assert float(art["porosity_rule_I"]) == pytest.approx(float(fluid["porosity/rule_I"]))
    solid = read_artifact(run / "results/A/pore/solid_01.h5")
    # pore.spacing per-axis (default): N cells on every edge, h_z = L_z / N < h_x
    assert solid["solid"].shape == (20, 20, 20) and solid.units["voxel_size"] == "m"
    h = solid["voxel_size"]
    assert h[0] == h[1] and h[2] < h[0]
    np.testing.assert_allclose(h * 20, solid["box_hi"] - solid["box_lo"], rtol=1e-12)
    log = (run / "logs/pore/A/fluid_01.log").read_text()
    assert "porosity connected_sample" in log
    flow_log = (run / "logs/flow/A/stokes_01_x.log").read_text()
    assert "converged=True" in flow_log


def test_non_converged_solve_is_written_and_flagged(run):
    stokes = read_artifact(run / "results/N/flow/stokes_01_x.h5")
    assert not bool(stokes.attrs.get("converged", stokes.data.get("converged")))
    art = read_artifact(run / "results/N/upscale/K_01.h5")
    assert art["converged"].tolist() == [False, False, False]
    assert art["solved"].tolist() == [True, False, False]
    assert not art.attrs["all_converged"]
    assert np.isfinite(art["residual"][0]) and art["residual"][0] > 0
    assert np.isfinite(art["K_diag"][0]) and np.isnan(art["K_diag"][1:]).all()
    assert "WARNING" in (run / "logs/upscale/N/K_01.log").read_text()


def test_subvoxel_boundary_reads_the_snapshot_spheres(run):
    """flow.boundary: subvoxel declares the DEM snapshot as an input of the flow job and
    solves on the same rule-I domain with the walls on the sphere surfaces."""
    log = (run / "logs/flow/S/stokes_01_x.log").read_text()
    assert "subvoxel boundary: 150 spheres" in log and "converged=True" in log
    s = read_artifact(run / "results/S/flow/stokes_01_x.h5")
    a = read_artifact(run / "results/A/flow/stokes_01_x.h5")
    assert s.attrs["boundary"] == "subvoxel" and a.attrs["boundary"] == "staircase"
    # the same rule-I domain: the summaries' mid-plane fluid masks agree
    for plane in ("x", "y", "z"):
        key = f"slices/{plane}/fluid"
        assert np.array_equal(np.asarray(s[key]), np.asarray(a[key])), key
    ks = float(read_artifact(run / "results/S/upscale/K_01.h5")["K_diag"][0])
    ka = float(read_artifact(run / "results/A/upscale/K_01.h5")["K_diag"][0])
    assert ks > 0 and ks != pytest.approx(ka, rel=1e-3)
    assert ks == pytest.approx(ka, rel=0.5)


def test_cutcell_boundary_solves_on_its_own_mask(run):
    """flow.boundary: cutcell reads the snapshot too, solves on the cut-cell mask (more
    cells than rule I) and upscales with it (anisotropic per-axis cells here)."""
    log = (run / "logs/flow/C/stokes_01_x.log").read_text()
    assert "cutcell boundary: 150 spheres" in log and "converged=True" in log
    assert "cut cells: fluid fraction" in log
    c = read_artifact(run / "results/C/flow/stokes_01_x.h5")
    a = read_artifact(run / "results/A/flow/stokes_01_x.h5")
    assert c.attrs["boundary"] == "cutcell"
    # the K artifacts say which boundary made them (the fit table and summary show it)
    assert read_artifact(run / "results/C/upscale/K_01.h5").attrs["boundary"] == "cutcell"
    assert read_artifact(run / "results/A/upscale/K_01.h5").attrs["boundary"] == "staircase"
    assert (np.asarray(c["slices/x/fluid"]).sum() > np.asarray(a["slices/x/fluid"]).sum())
    kc = float(read_artifact(run / "results/C/upscale/K_01.h5")["K_diag"][0])
    ks = float(read_artifact(run / "results/S/upscale/K_01.h5")["K_diag"][0])
    assert kc > 0 and kc != pytest.approx(ks, rel=1e-3) and kc == pytest.approx(ks, rel=0.5)


def test_comparison_chain_runs_through_the_main_rules(run):
    """The comparison of A on 16^3: one rule-I grid (a convention changes no voxel), then per
    convention its own domains, solves and K, all by the rules of the main chain with the
    path prefix comparison/{conv}/n16/ and that convention's stage keys."""
    comp = run / "results/A/comparison"
    solid = read_artifact(comp / "n16/pore/solid_01.h5")
    # per-axis spacing (the default): grid_n cells along every edge of the DEM box
    assert solid["solid"].shape == (16, 16, 16) and solid.attrs["grid_n"] == 16
    assert solid.attrs["spacing"] == "per-axis"
    cleanup = {"as-printed": "none", "hybge-flow3d": "hybge-flow3d"}
    for conv, formula in (("as-printed", "eq19"), ("hybge-flow3d", "hybge-flow3d")):
        chain = comp / conv / "n16"
        assert read_artifact(chain / "pore/fluid_01_x.h5").attrs["cleanup"] == cleanup[conv]
        k = read_artifact(chain / "upscale/K_01.h5")
        assert k.attrs["conventions"] == conv and k.attrs["formula"] == formula
        assert np.all(k["K_diag"] > 0) and k["converged"].all()
        assert not list((chain / "flow/tmp").glob("*.h5"))  # temp() fields removed
        wall = read_artifact(chain / "flow/stokes_01_x.h5").attrs["wall"]
        assert wall == {"as-printed": "corner_zero", "hybge-flow3d": "reflect"}[conv]
        assert "converged=True" in (
            run / f"logs/flow/A/comparison/{conv}/n16/stokes_01_x.log").read_text()
    assert (run / "logs/pore/A/comparison/n16/solid_01.log").is_file()
    table = (comp / "table.csv").read_text()
    assert "as-printed" in table and "hybge-flow3d" in table


def test_failing_script_logs_the_exception_and_its_input(tmp_path):
    """A script that fails (here: pore_voxelize on a truncated DEM snapshot) leaves the
    exception, its traceback and the job's input in the job's log, fails the job and
    leaves no output behind (flowup.workflow_log.script_log)."""
    copy_workflow(tmp_path, tiny_config(grid_n=16))
    snap = tmp_path / "results/A/dem/snap_01.h5"
    snap.parent.mkdir(parents=True)
    snap.write_bytes(b"\x89HDF\r\n\x1a\n truncated")
    out = snakemake(tmp_path, "results/A/pore/solid_01.h5", check=False)
    assert out.returncode != 0
    log = (tmp_path / "logs/pore/A/solid_01.log").read_text()
    assert "ERROR rule pore_voxelize failed" in log
    assert "input: ['results/A/dem/snap_01.h5']" in log
    assert "Traceback (most recent call last)" in log and "ArtifactError" in log
    assert "results/A/dem/snap_01.h5" in log.splitlines()[-1]  # the error names the file
    assert not (tmp_path / "results/A/pore/solid_01.h5").exists()
