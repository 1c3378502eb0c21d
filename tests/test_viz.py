"""ParaView sidecars: well-formed XDMF referencing existing datasets of matching shape."""

import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from _require import require_module

from flowup import viz
from flowup.flow import cell_centred_velocity
from flowup.io import ArtifactError, write_artifact
from flowup.report import synthetic as S


def check_xdmf(xdmf: Path) -> ET.Element:
    """Parse the XDMF; every HDF DataItem names an existing dataset of the stated shape."""
    root = ET.fromstring(xdmf.read_text())
    assert root.tag == "Xdmf"
    items = [d for d in root.iter("DataItem") if d.get("Format") == "HDF"]
    assert items
    for item in items:
        fname, dset = item.text.strip().split(":", 1)
        with h5py.File(xdmf.parent / fname, "r") as h5:
            assert dset in h5, f"{dset} not in {fname}"
            dims = tuple(int(x) for x in item.get("Dimensions").split())
            assert h5[dset].shape == dims
    return root


def test_cell_centred_velocity():
    vx = np.arange(3)[:, None, None] * np.ones((3, 1, 1))  # 2 cells along x
    vy = np.zeros((2, 2, 1))
    vz = np.zeros((2, 1, 2))
    vz[:, :, 1] = 4.0
    v = cell_centred_velocity(vx, vy, vz)
    assert v.shape == (2, 1, 1, 3)
    np.testing.assert_allclose(v[:, 0, 0, 0], [0.5, 1.5])
    np.testing.assert_allclose(v[:, 0, 0, 2], [2.0, 2.0])
    with pytest.raises(ValueError):
        cell_centred_velocity(vx, vy, np.zeros((2, 1, 3)))


def test_paraview_order_puts_x_fastest():
    a = np.arange(24).reshape(4, 3, 2)
    b = viz.paraview_order(a)
    assert b.shape == (2, 3, 4) and b.flags["C_CONTIGUOUS"]
    assert b[1, 2, 3] == a[3, 2, 1]


def test_flow_sidecar(tmp_path):
    p = S.write_stokes(tmp_path / "stokes_01_x.h5", 6, 0)
    xdmf = viz.write_flow_viewable(p)
    assert xdmf == tmp_path / "stokes_01_x.xdmf"
    root = check_xdmf(xdmf)
    topo = root.find(".//Topology")
    assert topo.get("TopologyType") == "3DCoRectMesh" and topo.get("Dimensions") == "7 7 7"
    names = {a.get("Name"): a for a in root.iter("Attribute")}
    assert set(names) == {"pressure", "velocity", "speed", "fluid"}
    assert names["velocity"].get("AttributeType") == "Vector"
    assert all(a.get("Center") == "Cell" for a in names.values())
    with h5py.File(tmp_path / "stokes_01_x.viz.h5", "r") as h5, h5py.File(p, "r") as src:
        np.testing.assert_allclose(h5["pressure"][()], src["pressure"][()].transpose(2, 1, 0),
                                   rtol=1e-6)
        assert h5["velocity"].shape == (6, 6, 6, 3)
    assert viz.xdmf_for_artifact(p) == xdmf.read_text()


def test_voxels_with_origin_and_anisotropic_grid(tmp_path):
    solid = np.zeros((4, 3, 2), bool)
    solid[0] = True
    p = write_artifact(tmp_path / "solid_01.h5",
                       {"solid": (solid, "bool"), "voxel_size": (0.5, "m"),
                        "origin": (np.array([1.0, 2.0, 3.0]), "m")})
    root = check_xdmf(viz.write_viewable(p))
    assert root.find(".//Topology").get("Dimensions") == "3 4 5"
    origin, spacing = root.find(".//Geometry").findall("DataItem")
    assert [float(v) for v in origin.text.split()] == [3.0, 2.0, 1.0]  # z, y, x
    assert [float(v) for v in spacing.text.split()] == [0.5, 0.5, 0.5]


def test_particles_reference_artifact_directly(tmp_path):
    p = S.write_snapshot(tmp_path / "snap_01.h5", n=7)
    xdmf = viz.write_viewable(p)
    root = check_xdmf(xdmf)
    assert root.find(".//Topology").get("TopologyType") == "Polyvertex"
    assert root.find(".//Topology").get("NumberOfElements") == "7"
    assert {a.get("Name") for a in root.iter("Attribute")} == {"radius", "diameter"}
    assert not (tmp_path / "snap_01.viz.h5").exists()


def test_main_and_errors(tmp_path, capsys):
    p = S.write_snapshot(tmp_path / "snap_01.h5", n=3)
    other = write_artifact(tmp_path / "other.h5", {"x": (np.ones(3), "1")})
    assert viz.main([str(p)]) == 0
    assert viz.main([str(other)]) == 1
    assert "no ParaView view" in capsys.readouterr().err
    with pytest.raises(ArtifactError):
        viz.write_flow_viewable(other)


def test_vtk_xdmf_reader_opens_every_view_where_it_belongs(tmp_path):
    """VTK's XDMF reader (ParaView's "XDMF Reader") opens the three kinds of view: cell
    arrays land on the right cells (flowup [ix, iy, iz] at ParaView x, y, z), the grid
    sits at the artifact's origin, the particles carry their radii."""
    vtk = require_module("vtk")  # the test extra; a failure under CI
    from vtk.util.numpy_support import vtk_to_numpy

    def read(xdmf):
        r = vtk.vtkXdmfReader()
        r.SetFileName(str(xdmf))
        r.Update()
        return r.GetOutputDataObject(0)

    p = S.write_stokes(tmp_path / "stokes_01_x.h5", 6, 0)
    img = read(viz.write_viewable(p))
    with h5py.File(p, "r") as src:
        pressure = src["pressure"][()]
        h = float(src["voxel_size"][()]) if "voxel_size" in src else float(
            src.attrs["voxel_size"])
    assert img.GetDimensions() == (7, 7, 7)
    assert img.GetSpacing() == pytest.approx((h, h, h))
    got = vtk_to_numpy(img.GetCellData().GetArray("pressure")).reshape(6, 6, 6)  # x fastest
    np.testing.assert_allclose(got.transpose(2, 1, 0), pressure, rtol=1e-6)
    assert img.GetCellData().GetArray("velocity").GetNumberOfComponents() == 3

    solid = np.zeros((4, 3, 2), bool)
    solid[3, 2, 1] = True
    v = write_artifact(tmp_path / "solid_01.h5",
                       {"solid": (solid, "bool"), "voxel_size": (0.5, "m"),
                        "origin": (np.array([1.0, 2.0, 3.0]), "m")})
    img = read(viz.write_viewable(v))
    assert img.GetOrigin() == pytest.approx((1.0, 2.0, 3.0))
    assert img.GetDimensions() == (5, 4, 3)
    cells = vtk_to_numpy(img.GetCellData().GetArray("solid"))
    # the one solid cell is the last one: x = 3, y = 2, z = 1 -> flat index 3 + 4 (2 + 3 * 1)
    assert list(np.flatnonzero(cells)) == [3 + 4 * (2 + 3 * 1)]

    s = S.write_snapshot(tmp_path / "snap_01.h5", n=7)
    pts = read(viz.write_viewable(s))
    with h5py.File(s, "r") as src:
        np.testing.assert_allclose(vtk_to_numpy(pts.GetPoints().GetData()), src["positions"][()])
        np.testing.assert_allclose(vtk_to_numpy(pts.GetPointData().GetArray("radius")),
                                   src["radii"][()])
