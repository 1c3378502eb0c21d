"""Artifact convention: atomic writes, compression, units, provenance, loud reads."""

import json
import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

import flowup
from flowup.io import (
    PROVENANCE_KEYS,
    ArtifactError,
    config_hash,
    describe_artifact,
    provenance,
    read_artifact,
    write_artifact,
)


def _write(path, **kw):
    data = {
        "pressure": (np.linspace(0, 1, 1000).reshape(10, 10, 10), "Pa"),
        "velocity/x": (np.ones((11, 10, 10)), "m/s"),
        "mask": (np.eye(4, dtype=bool), "bool"),
        "porosity": (0.38, "1"),
    }
    prov = provenance(case="A", wildcards={"snap": "01"}, config={"n": 1})
    attrs = {"axis": 0, "meta": {"a": 1}}
    return write_artifact(path, data, attrs=attrs, provenance_attrs=prov, **kw)


def test_roundtrip_units_provenance_compression(tmp_path):
    path = _write(tmp_path / "sub" / "a.h5")
    art = read_artifact(path)
    assert art.units == {"pressure": "Pa", "velocity/x": "m/s", "mask": "bool", "porosity": "1"}
    assert art["mask"].dtype == bool and art["mask"][1, 1] and not art["mask"][0, 1]
    assert float(art["porosity"]) == 0.38
    for key in PROVENANCE_KEYS:
        assert key in art.attrs
    assert art.attrs["flowup_version"] == flowup.__version__
    assert art.attrs["case"] == "A"
    assert json.loads(art.attrs["wildcards"]) == {"snap": "01"}
    assert art.attrs["config_hash"] == config_hash({"n": 1})
    assert json.loads(art.attrs["meta"]) == {"a": 1}
    with h5py.File(path) as h5:
        assert h5["pressure"].compression == "gzip"
        assert h5["pressure"].shuffle
    # no temporary files left behind
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["a.h5"]


def test_missing_units_rejected_and_nothing_written(tmp_path):
    target = tmp_path / "b.h5"
    with pytest.raises(ArtifactError, match="units"):
        write_artifact(target, {"x": (np.ones(3), "")})
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_no_final_file(tmp_path):
    target = tmp_path / "c.h5"

    class Boom:
        def __array__(self, *a, **k):
            raise RuntimeError("disk full (simulated)")

    with pytest.raises(RuntimeError, match="disk full"):
        write_artifact(target, {"good": (np.ones(3), "m"), "bad": (Boom(), "m")})
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_killed_writer_temporary_is_removed_by_the_next_write(tmp_path):
    """kill -9 between the write and the rename leaves a temporary file that no ``except``
    can remove; the next writer of the same path removes it (its PID is dead), and leaves
    the temporary of a writer that is still alive."""
    target = tmp_path / "K_01.h5"
    killed = subprocess.run(
        [sys.executable, "-c",
         "import os, signal, sys\n"
         "from flowup.io import write_atomic\n"
         "def write(tmp):\n"
         "    tmp.write_bytes(b'half')\n"
         "    os.kill(os.getpid(), signal.SIGKILL)\n"
         "write_atomic(sys.argv[1], write, tmp_suffix='.tmp.h5')\n",
         str(target)],
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
    )
    assert killed.returncode == -signal.SIGKILL
    (orphan,) = tmp_path.iterdir()
    assert orphan.name.startswith(".K_01.h5.") and orphan.name.endswith(".tmp.h5"), orphan
    with subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]) as alive:
        try:
            busy = tmp_path / f".K_01.h5.{alive.pid}.tmp.h5"
            busy.write_bytes(b"in progress")
            _write(target)
            assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["K_01.h5", busy.name])
        finally:
            alive.kill()
    read_artifact(target)


def test_failed_rewrite_keeps_previous_good_file(tmp_path):
    target = _write(tmp_path / "d.h5")
    before = target.read_bytes()
    with pytest.raises(ArtifactError):
        write_artifact(target, {"x": (np.ones(3), "")})
    assert target.read_bytes() == before


def test_truncated_file_error_names_file(tmp_path):
    path = _write(tmp_path / "e.h5")
    blob = path.read_bytes()
    path.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(ArtifactError, match=str(path)):
        read_artifact(path)
    with pytest.raises(ArtifactError, match="e.h5"):
        describe_artifact(path)


def test_missing_and_absent_dataset_errors(tmp_path):
    with pytest.raises(ArtifactError, match="does not exist"):
        read_artifact(tmp_path / "none.h5")
    path = _write(tmp_path / "f.h5")
    with pytest.raises(ArtifactError, match="missing dataset"):
        read_artifact(path, names=["nope"])
    with pytest.raises(ArtifactError, match="no dataset 'nope'"):
        read_artifact(path)["nope"]


def test_describe_lists_shapes_units_and_provenance(tmp_path):
    text = describe_artifact(_write(tmp_path / "g.h5"))
    assert "pressure  [10x10x10 float64] units=Pa" in text
    assert "x  [11x10x10 float64] units=m/s" in text
    assert "flowup_version = " + flowup.__version__ in text
    assert "case = A" in text


def test_hdf5_locking_disabled_for_network_disks():
    assert os.environ.get("HDF5_USE_FILE_LOCKING") == "FALSE"
