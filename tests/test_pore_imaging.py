"""Image readers of ``flowup permeability`` (npy, raw, tif, flowup voxel HDF5)."""

import numpy as np
import pytest
import tifffile

from flowup.dem.snapshot import Snapshot
from flowup.imaging import ImageError, parse_shape, read_image
from flowup.io import provenance, write_artifact
from flowup.pore import voxel_grid
from flowup.pore.io import write_solid


def _one_sphere():
    """A DEM snapshot of one sphere in a unit box (write_solid records its metadata)."""
    return Snapshot(ids=np.ones(1), positions=np.zeros((1, 3)), radii=np.ones(1),
                    wall_positions=np.array([0.0, 1, 0, 1, 0, 1]), wall_stress=np.zeros(6),
                    target_stress=0.0, load_kpa=0.0, kinetic_energy=0.0,
                    unbalanced_force_ratio=0.0, steps=0, step=0, level=1, attrs={})

def _image():
    rng = np.random.default_rng(0)
    return (rng.random((5, 6, 7)) < 0.3).astype(np.uint8) * 255


def test_npy_bool_and_integer(tmp_path):
    img = _image()
    np.save(tmp_path / "a.npy", img)
    np.save(tmp_path / "b.npy", img > 0)
    np.save(tmp_path / "c.npy", img.astype(np.int16) * -1)  # any nonzero is solid
    for name in "abc":
        out = read_image(tmp_path / f"{name}.npy")
        np.testing.assert_array_equal(out.solid, img > 0)
        assert out.voxel_size is None
    assert out.porosity == pytest.approx(1 - (img > 0).mean())


def test_raw_c_and_f_order(tmp_path):
    img = _image()
    img.tofile(tmp_path / "a.raw")
    out = read_image(tmp_path / "a.raw", shape=(5, 6, 7))
    np.testing.assert_array_equal(out.solid, img > 0)
    np.asfortranarray(img).ravel(order="F").tofile(tmp_path / "f.raw")
    out = read_image(tmp_path / "f.raw", shape=(5, 6, 7), order="F")
    np.testing.assert_array_equal(out.solid, img > 0)
    (img.astype("<u2")).tofile(tmp_path / "u16.raw")
    out = read_image(tmp_path / "u16.raw", shape=(5, 6, 7), dtype="<u2")
    np.testing.assert_array_equal(out.solid, img > 0)


def test_raw_errors_name_the_file(tmp_path):
    _image().tofile(tmp_path / "a.raw")
    with pytest.raises(ImageError, match=r"a\.raw.*--shape"):
        read_image(tmp_path / "a.raw")
    with pytest.raises(ImageError, match=r"a\.raw: file has 210 bytes but shape"):
        read_image(tmp_path / "a.raw", shape=(5, 6, 8))
    with pytest.raises(ImageError, match="not an integer type"):
        read_image(tmp_path / "a.raw", shape=(5, 6, 7), dtype="float32")


def test_tiff_stack(tmp_path):
    img = _image()
    tifffile.imwrite(tmp_path / "a.tif", img)
    out = read_image(tmp_path / "a.tif")
    np.testing.assert_array_equal(out.solid, img > 0)
    tifffile.imwrite(tmp_path / "flat.tiff", img[0])
    with pytest.raises(ImageError, match=r"flat\.tiff: need a 3D image"):
        read_image(tmp_path / "flat.tiff")


def test_flowup_voxel_artifact(tmp_path):
    solid = _image() > 0
    grid = voxel_grid(np.zeros(3), np.array([5, 6, 7]) * 1e-5, 7)
    snap = _one_sphere()
    write_solid(tmp_path / "solid_01.h5", solid, grid, snap, 7, provenance(case="T"))
    out = read_image(tmp_path / "solid_01.h5")
    np.testing.assert_array_equal(out.solid, solid)
    assert out.voxel_size == pytest.approx(1e-5)
    write_artifact(tmp_path / "other.h5", {"x": (np.ones(3), "1")})
    with pytest.raises(ImageError, match=r"other\.h5: not a flowup voxel artifact"):
        read_image(tmp_path / "other.h5")


def test_unreadable_and_unknown(tmp_path):
    (tmp_path / "bad.npy").write_bytes(b"not numpy")
    with pytest.raises(ImageError, match=r"bad\.npy: cannot read"):
        read_image(tmp_path / "bad.npy")
    (tmp_path / "bad.tif").write_bytes(b"II*\x00garbage")
    with pytest.raises(ImageError, match=r"bad\.tif: (cannot read|need a 3D image)"):
        read_image(tmp_path / "bad.tif")
    with pytest.raises(ImageError, match="unknown image format"):
        read_image(tmp_path / "a.png")
    with pytest.raises(ImageError, match="no such file"):
        read_image(tmp_path / "missing.npy")
    np.save(tmp_path / "f.npy", np.zeros((3, 3, 3), dtype=float))
    with pytest.raises(ImageError, match="bool or integer"):
        read_image(tmp_path / "f.npy")


def test_parse_shape():
    assert parse_shape("4,5,6") == (4, 5, 6) and parse_shape("4x5x6") == (4, 5, 6)
    for bad in ("4,5", "a,b,c", "0,1,1"):
        with pytest.raises(ValueError):
            parse_shape(bad)
