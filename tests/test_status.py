"""flowup status on a synthetic results tree."""

import json
import os
import time

import pytest

from flowup import status
from flowup.report import synthetic as S

CONFIG = """\
profile: quick
profiles:
  quick: {box_length: 4.64e-3, grid_n: 48}
defaults:
  dem: {loads_kpa: [100, 200, 100]}
cases:
  A: {}
  B: {base: A, flow: {axes: [x]}}
"""


@pytest.fixture
def tree(tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "cases.yaml").write_text(CONFIG)
    res = tmp_path / "results"
    # A: complete except one non-converged solve
    for snap in ("01", "02", "03"):
        S.write_snapshot(res / "A" / "dem" / f"snap_{snap}.h5", n=10)
        S.write_solid(res / "A" / "pore" / f"solid_{snap}.h5", 8)
        S.write_solid(res / "A" / "upscale" / f"K_{snap}.h5", 8)
        for ax, a in zip("xyz", range(3), strict=True):
            (res / "A" / "pore" / f"fluid_{snap}_{ax}.h5").write_bytes(b"")
            S.write_stokes(res / "A" / "flow" / f"stokes_{snap}_{ax}.h5", 8, a,
                           converged=not (snap == "02" and ax == "z"))
    t = S.table_frame("A", loads=(100, 200, 100))
    (res / "A" / "fit").mkdir(parents=True)
    t.to_csv(res / "A" / "fit" / "table.csv", index=False)
    S.write_ck_fit(t, res / "A" / "fit" / "ck_fit.json")
    # B: one snapshot, a failed level marker and an error log for the next one
    S.write_snapshot(res / "B" / "dem" / "snap_01.h5", n=10)
    (res / "B" / "dem" / "snap_02.h5.failed").write_text("LIGGGHTS exploded")
    logs = tmp_path / "logs" / "flow" / "B"
    logs.mkdir(parents=True)
    (logs / "stokes_01_x.log").write_text("Traceback (most recent call last):\nValueError: x\n")
    # an error log whose output was written afterwards is not a failure
    old = tmp_path / "logs" / "dem" / "B"
    old.mkdir(parents=True)
    (old / "snap_01.log").write_text("Error: first attempt\n")
    past = time.time() - 100
    os.utime(old / "snap_01.log", (past, past))
    # Biot
    S.write_biot(res / "biot" / "examples" / "ex61_ck0.h5", "ex61_ck0", M=4)
    (res / "biot" / "examples").mkdir(parents=True, exist_ok=True)
    (res / "biot" / "examples" / "ex61_ck5.failed").write_text("")
    return tmp_path


def test_collect_counts(tree):
    st = status.collect(tree / "results", tree / "config" / "cases.yaml", tree / "logs")
    a, b = st["cases"]["A"], st["cases"]["B"]
    assert a["snapshots"] == {"done": 3, "expected": 3, "failed": 0, "pending": 0}
    assert a["geometries"]["done"] == 3 and a["domains"]["done"] == 9
    assert a["solves"]["done"] == 8 and a["solves"]["failed"] == 1
    assert a["solves"]["expected"] == 9 and a["not_converged"] == ["02_z"]
    assert a["conductivities"]["done"] == 3 and a["table"]["done"] == 1
    assert a["fit"]["done"] == 1 and a["biot"]["done"] == 0
    assert a["state"] == "failed"
    assert b["snapshots"]["done"] == 1 and b["snapshots"]["expected"] == 3
    assert b["solves"]["expected"] == 3 and b["solves"]["done"] == 0
    assert any(f.endswith("snap_02.h5.failed") for f in b["failed"])
    assert any(f.endswith("stokes_01_x.log") for f in b["failed"])
    assert not any(f.endswith("snap_01.log") for f in b["failed"])
    assert b["state"] == "failed"
    assert st["biot_examples"]["ex61_ck0"] == "done"
    assert st["biot_examples"]["ex61_ck5"] == "failed"
    assert st["biot_examples"]["ex63_soft"] == "pending"


def test_main_text_and_json(tree, capsys, monkeypatch):
    monkeypatch.chdir(tree)
    assert status.main(["results"]) == 0
    out = capsys.readouterr().out
    assert "expected counts from" in out and "A: not converged: 02_z" in out
    assert "8/9" in out
    assert status.main(["results", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cases"]["A"]["solves"]["not_converged"] == 1


def test_biot_studies_are_the_shipped_examples(tree):
    from flowup.biot.study import example_names

    ex = tree / "results" / "biot" / "examples"
    (ex / "mine.json").write_text("{}")
    st = status.collect(tree / "results", tree / "config" / "cases.yaml")
    # the shipped studies the workflow runs, plus one found in the results
    assert list(st["biot_examples"]) == [*example_names(), "mine"]
    assert st["biot_examples"]["ex61_ck0"] == "done"
    assert st["biot_examples"]["ex61_ck5"] == "failed"


def test_unreadable_fit_is_failed(tree):
    (tree / "results" / "A" / "fit" / "ck_fit.json").write_text("{}")
    a = status.collect(tree / "results", tree / "config" / "cases.yaml")["cases"]["A"]
    assert a["fit"]["failed"] == 1 and a["fit"]["done"] == 0
    assert any("ck_fit.json (unreadable" in f for f in a["failed"])


def test_without_config_and_pending(tmp_path, capsys):
    res = tmp_path / "results"
    S.write_snapshot(res / "Z" / "dem" / "snap_01.h5", n=5)
    st = status.collect(res)
    z = st["cases"]["Z"]
    assert z["snapshots"] == {"done": 1, "expected": -1, "failed": 0, "pending": 0}
    assert z["state"] == "in progress"
    assert "1/?" in status.format_status(st)
    # a config named on the command line must exist
    assert status.main([str(res), "--config", str(tmp_path / "absent.yaml")]) == 1
    assert "absent.yaml: config file not found" in capsys.readouterr().err


def test_config_overlays_layer_like_snakemake(tree, capsys):
    """--config cases.yaml --config overlay.yaml: the overlay's keys win (A solves only x)
    and its run_cases drops B from the expected cases."""
    overlay = tree / "config" / "overlay.yaml"
    overlay.write_text("run_cases: [A]\ncases:\n  A: {flow: {axes: [x]}}\n")
    st = status.collect(tree / "results", [tree / "config" / "cases.yaml", overlay])
    assert st["cases"]["A"]["solves"]["expected"] == 3
    # B is no longer expected; its directory is still listed, with unknown counts
    assert st["cases"]["B"]["snapshots"]["expected"] == -1
    assert status.main([str(tree / "results"), "--config", str(tree / "config" / "cases.yaml"),
                        "--config", str(overlay)]) == 0
    assert "cases.yaml + " in capsys.readouterr().out


def test_the_run_config_in_results_is_the_default(tree, capsys, monkeypatch):
    """results/config.yaml (the merged config the workflow writes, rule report_config)
    comes before config/cases.yaml: a run made with an overlay is counted against it."""
    from flowup.config import load_config, merge_config, run_config_text

    merged = merge_config(load_config(tree / "config" / "cases.yaml"),
                          {"run_cases": ["A"], "cases": {"A": {"flow": {"axes": ["x"]}}}})
    (tree / "results" / "config.yaml").write_text(run_config_text(merged, "a run"))
    monkeypatch.chdir(tree)
    assert status.main(["results", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["config"].endswith("config.yaml") and "cases.yaml" not in data["config"]
    assert data["cases"]["A"]["solves"]["expected"] == 3
    # the pore stage writes the domains of all three axes whatever the case solves
    assert data["cases"]["A"]["domains"]["expected"] == 9
    assert data["cases"]["B"]["snapshots"]["expected"] == -1
    # --config still overrides it
    assert status.main(["results", "--json", "--config", "config/cases.yaml"]) == 0
    assert json.loads(capsys.readouterr().out)["cases"]["A"]["solves"]["expected"] == 9


def test_missing_results_dir(tmp_path, capsys):
    assert status.main([str(tmp_path / "nope")]) == 1
    assert "no such results directory" in capsys.readouterr().err


def test_dispatch_from_flowup_cli(tree, capsys):
    from flowup.cli import main

    assert main(["status", str(tree / "results"), "--json"]) == 0
    assert "cases" in json.loads(capsys.readouterr().out)


def test_richardson_study_pending_done_and_fine_solves(tmp_path):
    (tmp_path / "config").mkdir()
    (tmp_path / "config" / "cases.yaml").write_text(
        CONFIG.replace("  A: {}", '  A: {richardson: {snapshots: ["02"]}}'))
    res = tmp_path / "results"
    S.write_snapshot(res / "A" / "dem" / "snap_01.h5", n=10)
    st = status.collect(res, tmp_path / "config" / "cases.yaml")
    assert st["cases"]["A"]["richardson"]["expected"] == 1
    assert st["cases"]["B"]["richardson"]["expected"] == 0
    text = status.format_status(st)
    assert text.splitlines()[3].endswith("pending") and text.splitlines()[4].endswith("-")
    fine = res / "A" / "richardson" / "n96" / "flow"
    S.write_stokes(fine / "stokes_02_x.h5", 8, 0, converged=False)
    (res / "A" / "richardson" / "estimate.csv").write_text("snap\n02\n")
    st = status.collect(res, tmp_path / "config" / "cases.yaml")
    assert st["cases"]["A"]["richardson"]["done"] == 1
    assert st["cases"]["A"]["not_converged"] == ["n96/02_x"]


def test_failed_fine_job_is_not_hidden_by_the_main_chain_output(tmp_path):
    res, logs = tmp_path / "results", tmp_path / "logs"
    S.write_stokes(res / "A" / "flow" / "stokes_01_x.h5", 8, 0)  # main chain: fine
    past = time.time() - 100
    os.utime(res / "A" / "flow" / "stokes_01_x.h5", (past, past))
    # the jobs of every chain log under logs/<stage>/<case>/<chain>
    for chain in ("richardson/n96", "comparison/hybge-flow3d/n96"):
        bad = logs / "flow" / "A" / chain / "stokes_01_x.log"
        bad.parent.mkdir(parents=True)
        bad.write_text("Traceback (most recent call last):\nMemoryError\n")
        os.utime(bad, (past - 50, past - 50))  # older than the main output
        assert status.failed_logs(logs, "A", res / "A") == [str(bad)]
        S.write_stokes(res / "A" / chain / "flow" / "stokes_01_x.h5", 8, 0)
        assert status.failed_logs(logs, "A", res / "A") == []


def test_disk_use_per_stage_counts_links_once(tmp_path, capsys):
    res = tmp_path / "results"
    sizes = {"A/dem/snap_01.h5": 1000, "A/pore/solid_01.h5": 300, "A/flow/stokes_01_x.h5": 50,
             "A/flow/tmp/fields_01_x.h5": 4000, "A/upscale/K_01.h5": 20,
             "A/richardson/n96/flow/stokes_01_x.h5": 70, "biot/cases/A.json": 5,
             "figures/A/flow_slices.png": 7, "summary.md": 3}
    for rel, n in sizes.items():
        (res / rel).parent.mkdir(parents=True, exist_ok=True)
        (res / rel).write_bytes(b"\0" * n)
    # a kept field is a hard link to its temp() original: counted once
    os.link(res / "A/flow/tmp/fields_01_x.h5", res / "A/flow/fields_01_x.h5")
    d = status.disk_usage(res)
    assert d["total"] == sum(sizes.values())
    assert d["stages"]["dem"] == 1000 and d["stages"]["pore"] == 300
    assert d["stages"]["flow"] == 4050 and d["stages"]["upscale"] == 20
    assert d["stages"]["richardson"] == 70 and d["stages"]["biot"] == 5
    assert d["stages"]["report"] == 10
    assert d["cases"] == {"A": 1000 + 300 + 4050 + 20 + 70}
    assert d["flow_kept"] + d["flow_temporary"] == 4000
    (res / "A/flow/tmp/fields_01_x.h5").unlink()  # Snakemake deletes the temp() file
    d = status.disk_usage(res)
    assert d["flow_kept"] == 4000 and d["flow_temporary"] == 0
    assert status.main([str(res)]) == 0
    out = capsys.readouterr().out
    assert "in all; per stage: dem 1.00 kB, pore 300 B, flow 4.05 kB" in out
    assert "kept full fields 4.00 kB, temporary 0 B" in out
