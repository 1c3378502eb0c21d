"""Make flowup artifacts open in ParaView without conversion scripts (XDMF sidecars).

For an artifact ``name.h5`` this writes ``name.xdmf`` beside it; open that file in
ParaView (reader "Xdmf3 Reader" or "XDMF Reader").  The artifact itself is never modified:

* **DEM snapshots** (``positions``, ``radii``, ``box_lo``/``box_hi``): the XDMF references
  the artifact's datasets directly (Polyvertex grid, point arrays ``radius`` and
  ``diameter``); render with the *Glyph* filter (Sphere, scale array ``diameter``, scale
  factor 1) or *Point Gaussian* (Gaussian radius array ``radius``).
* **Voxel geometries** (``solid`` of ``pore/solid_*.h5``, ``fluid`` of
  ``pore/fluid_*_*.h5``) and **Stokes solves** (``pressure``, staggered ``velocity/x|y|z``,
  ``fluid``): the XDMF describes a uniform grid (3DCoRectMesh) with cell data.  XDMF
  numbers grid axes slowest-first and ParaView maps the fastest array index to X, while
  flowup arrays are ``[ix, iy, iz]`` (z fastest); so the cell arrays are written, once,
  transposed to ``[iz, iy, ix]`` into a sidecar ``name.viz.h5`` (gzip), together with the
  cell-centred velocity (mean of the two faces of each cell) and its magnitude.  In
  ParaView x, y, z are then flowup's axes, in metres.

The workflow's stage scripts call :func:`write_stage_viewables` right after writing an
artifact (top-level config key ``viewable``, on by default for dem, pore and flow);
``flowup viz FILE.h5 ...`` makes existing artifacts viewable.
"""

from __future__ import annotations

import argparse
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowup.io import ArtifactError, write_atomic

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

import h5py  # noqa: E402  (after the locking setting, as in flowup.io)

XDMF_VERSION = "3.0"
VIZ_SUFFIX = ".viz.h5"
VELOCITY_FACES = ("velocity/x", "velocity/y", "velocity/z")


# --- numerics (pure) -----------------------------------------------------------------------


def paraview_order(a: np.ndarray) -> np.ndarray:
    """``[ix, iy, iz, ...]`` -> C-contiguous ``[iz, iy, ix, ...]`` (x fastest in memory)."""
    arr = np.asarray(a)
    axes = (2, 1, 0, *range(3, arr.ndim))
    return np.ascontiguousarray(arr.transpose(axes))


# --- XDMF construction ---------------------------------------------------------------------
_NUMBER_TYPES = {
    "f": ("Float", None),
    "i": ("Int", None),
    "u": ("UInt", None),
    "b": ("UChar", 1),
}


def _number_type(dtype: np.dtype) -> tuple[str, int]:
    dt = np.dtype(dtype)
    if dt.kind == "u" and dt.itemsize == 1:
        return "UChar", 1
    if dt.kind == "i" and dt.itemsize == 1:
        return "Char", 1
    if dt.kind not in _NUMBER_TYPES:
        raise ValueError(f"dtype {dt} cannot be described in XDMF")
    name, size = _NUMBER_TYPES[dt.kind]
    return name, size or dt.itemsize


@dataclass(frozen=True)
class H5Ref:
    """A dataset referenced from XDMF: file (relative to the .xdmf), path, shape, dtype."""

    file: str
    path: str
    shape: tuple[int, ...]
    dtype: np.dtype


def _data_item(parent: ET.Element, ref: H5Ref) -> ET.Element:
    ntype, prec = _number_type(ref.dtype)
    item = ET.SubElement(
        parent,
        "DataItem",
        Dimensions=" ".join(str(s) for s in ref.shape),
        NumberType=ntype,
        Precision=str(prec),
        Format="HDF",
    )
    item.text = f"{ref.file}:/{ref.path.lstrip('/')}"
    return item


def _xml_values(parent: ET.Element, values: Iterable[float]) -> ET.Element:
    vals = [float(v) for v in values]
    item = ET.SubElement(
        parent, "DataItem", Dimensions=str(len(vals)), NumberType="Float", Precision="8",
        Format="XML",
    )
    item.text = " ".join(repr(v) for v in vals)
    return item


def _document(name: str) -> tuple[ET.Element, ET.Element]:
    root = ET.Element("Xdmf", Version=XDMF_VERSION)
    domain = ET.SubElement(root, "Domain")
    grid = ET.SubElement(domain, "Grid", Name=name, GridType="Uniform")
    return root, grid


def _to_string(root: ET.Element) -> str:
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    return '<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n' + body + "\n"


def image_xdmf(
    name: str,
    cells: tuple[int, int, int],
    voxel_size: float | Iterable[float],
    origin: Iterable[float],
    attributes: Mapping[str, H5Ref],
) -> str:
    """XDMF of a uniform voxel grid with cell data.

    Parameters
    ----------
    name : str
        Grid name shown in ParaView.
    cells : (nx, ny, nz)
        Cells per axis (flowup order).
    voxel_size : float or (3,) float
        Edge of a voxel, or its edges ``(h_x, h_y, h_z)``, m.
    origin : (3,) float
        Corner of cell (0, 0, 0), m, flowup order (x, y, z).
    attributes : mapping
        Attribute name -> dataset in ParaView order: shape (nz, ny, nx) for scalars,
        (nz, ny, nx, 3) for vectors.
    """
    nx, ny, nz = (int(c) for c in cells)
    ox, oy, oz = (float(o) for o in origin)
    hx, hy, hz = (float(v) for v in np.broadcast_to(np.asarray(voxel_size, dtype=float), (3,)))
    root, grid = _document(name)
    ET.SubElement(grid, "Topology", TopologyType="3DCoRectMesh",
                  Dimensions=f"{nz + 1} {ny + 1} {nx + 1}")
    geom = ET.SubElement(grid, "Geometry", GeometryType="ORIGIN_DXDYDZ")
    # values listed slowest axis first (z, y, x), like the topology dimensions
    _xml_values(geom, (oz, oy, ox))
    _xml_values(geom, (hz, hy, hx))
    for attr_name, ref in attributes.items():
        if ref.shape[:3] != (nz, ny, nx):
            raise ValueError(
                f"attribute {attr_name!r}: shape {ref.shape} is not cell data of a "
                f"({nx}, {ny}, {nz}) grid in ParaView order ({nz}, {ny}, {nx}[, 3])"
            )
        kind = "Vector" if len(ref.shape) == 4 and ref.shape[3] == 3 else "Scalar"
        att = ET.SubElement(grid, "Attribute", Name=attr_name, AttributeType=kind,
                            Center="Cell")
        _data_item(att, ref)
    return _to_string(root)


def points_xdmf(
    name: str, positions: H5Ref, point_data: Mapping[str, H5Ref],
    function_data: Mapping[str, tuple[str, H5Ref]] | None = None,
) -> str:
    """XDMF of a point cloud (Polyvertex): ``positions`` (n, 3) m and point arrays (n,).

    ``function_data`` maps a name to (XDMF function of ``$0``, dataset), e.g. the diameter
    as ``("2*$0", radii)``.
    """
    n = positions.shape[0]
    if positions.shape != (n, 3):
        raise ValueError(f"positions must be (n, 3), got {positions.shape}")
    root, grid = _document(name)
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n),
                  NodesPerElement="1")
    geom = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
    _data_item(geom, positions)
    for attr_name, ref in point_data.items():
        if ref.shape[0] != n:
            raise ValueError(f"point array {attr_name!r} has {ref.shape[0]} values, not {n}")
        att = ET.SubElement(grid, "Attribute", Name=attr_name, AttributeType="Scalar",
                            Center="Node")
        _data_item(att, ref)
    for attr_name, (func, ref) in (function_data or {}).items():
        att = ET.SubElement(grid, "Attribute", Name=attr_name, AttributeType="Scalar",
                            Center="Node")
        fn = ET.SubElement(att, "DataItem", ItemType="Function", Function=func,
                           Dimensions=str(n))
        _data_item(fn, ref)
    return _to_string(root)


# --- artifacts -> sidecars -----------------------------------------------------------------
def sidecar_paths(h5_path: str | os.PathLike) -> tuple[Path, Path]:
    """(``name.xdmf``, ``name.viz.h5``) beside ``name.h5``."""
    p = Path(h5_path)
    return p.with_suffix(".xdmf"), p.with_name(p.stem + VIZ_SUFFIX)


def _ref(h5: h5py.File, path: str, file_label: str) -> H5Ref:
    d = h5[path]
    return H5Ref(file_label, path, tuple(int(s) for s in d.shape), d.dtype)


def _scalar(h5: h5py.File, name: str, default: Any = None) -> Any:
    if name in h5:
        return np.asarray(h5[name][()])
    if name in h5.attrs:
        return np.asarray(h5.attrs[name])
    return default


def artifact_kind(h5_path: str | os.PathLike) -> str:
    """``"particles"``, ``"flow"``, ``"voxels"`` (solid/fluid) or ``"unknown"``."""
    try:
        with h5py.File(h5_path, "r") as h5:
            if "positions" in h5 and "radii" in h5:
                return "particles"
            if "pressure" in h5 and all(v in h5 for v in VELOCITY_FACES):
                return "flow"
            if "solid" in h5 or "fluid" in h5:
                return "voxels"
    except OSError as exc:
        raise ArtifactError(f"{h5_path}: cannot read HDF5 artifact: {exc}") from exc
    return "unknown"


def particles_xdmf(h5_path: str | os.PathLike) -> str:
    """XDMF text for a DEM snapshot, referencing its datasets directly."""
    p = Path(h5_path)
    with h5py.File(p, "r") as h5:
        pos = _ref(h5, "positions", p.name)
        rad = _ref(h5, "radii", p.name)
    return points_xdmf(p.stem, pos, {"radius": rad}, {"diameter": ("2*$0", rad)})


def _write_sidecar(viz_path: Path, datasets: Mapping[str, tuple[np.ndarray, str]]) -> None:
    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as h5:
            h5.attrs["note"] = (
                "ParaView sidecar written by flowup.viz: cell arrays in [iz, iy, ix] order; "
                "open the .xdmf"
            )
            for name, (arr, units) in datasets.items():
                kw = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
                d = h5.create_dataset(name, data=arr, **kw)
                d.attrs["units"] = units

    write_atomic(viz_path, write, tmp_suffix=".tmp.h5")


def _voxel_meta(h5: h5py.File, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    h = _scalar(h5, "voxel_size")
    if h is None:
        raise ArtifactError(f"{h5.filename}: no voxel_size (dataset or attribute)")
    origin = _scalar(h5, "origin", np.zeros(3))
    origin = np.asarray(origin, dtype=float).reshape(-1)
    if origin.size != 3:
        origin = np.zeros(3)
    h = np.asarray(h, dtype=float).reshape(-1)
    if h.size not in (1, 3):
        raise ArtifactError(f"{h5.filename}: voxel_size must be one number or one per axis")
    return np.broadcast_to(h, (3,)).copy(), origin


def _xdmf_from_sidecar(p: Path, viz: Path, h: np.ndarray, origin: np.ndarray) -> str:
    with h5py.File(viz, "r") as h5:
        refs = {name: _ref(h5, name, viz.name) for name in h5 if isinstance(h5[name], h5py.Dataset)}
    shape = next(iter(refs.values())).shape[:3]
    nz, ny, nx = shape
    return image_xdmf(p.stem, (nx, ny, nz), h, origin, refs)


def write_voxels_viewable(h5_path: str | os.PathLike) -> Path:
    """Sidecar + XDMF for ``solid``/``fluid`` voxel artifacts; returns the ``.xdmf`` path."""
    p = Path(h5_path)
    xdmf, viz = sidecar_paths(p)
    with h5py.File(p, "r") as h5:
        datasets = {}
        shape = None
        for name in ("solid", "fluid"):
            if name in h5:
                arr = np.asarray(h5[name][()]).astype(np.uint8)
                shape = arr.shape
                datasets[name] = (paraview_order(arr), "bool")
        if shape is None:
            raise ArtifactError(f"{p}: neither 'solid' nor 'fluid' dataset")
        h, origin = _voxel_meta(h5, shape)
    _write_sidecar(viz, datasets)
    xdmf.write_text(_xdmf_from_sidecar(p, viz, h, origin))
    return xdmf


def write_flow_viewable(h5_path: str | os.PathLike) -> Path:
    """Sidecar + XDMF for a Stokes artifact (pressure, fluid, cell-centred velocity and
    its magnitude); returns the ``.xdmf`` path."""
    p = Path(h5_path)
    xdmf, viz = sidecar_paths(p)
    with h5py.File(p, "r") as h5:
        missing = [n for n in ("pressure", *VELOCITY_FACES) if n not in h5]
        if missing:
            raise ArtifactError(f"{p}: not a Stokes artifact (missing {missing})")
        pressure = np.asarray(h5["pressure"][()], dtype=float)
        from flowup.flow.solver import cell_centred_velocity  # scipy only when needed

        vel = cell_centred_velocity(*(h5[v][()] for v in VELOCITY_FACES))
        if vel.shape[:3] != pressure.shape:
            raise ArtifactError(f"{p}: pressure {pressure.shape} and velocity grid "
                                f"{vel.shape[:3]} differ")
        fluid = np.asarray(h5["fluid"][()]).astype(np.uint8) if "fluid" in h5 else None
        h, origin = _voxel_meta(h5, pressure.shape)
    # float32 is plenty for viewing and halves the sidecar
    datasets: dict[str, tuple[np.ndarray, str]] = {
        "pressure": (paraview_order(pressure.astype(np.float32)), "Pa"),
        "velocity": (paraview_order(vel.astype(np.float32)), "m/s"),
        "speed": (paraview_order(np.linalg.norm(vel, axis=-1).astype(np.float32)), "m/s"),
    }
    if fluid is not None:
        datasets["fluid"] = (paraview_order(fluid), "bool")
    _write_sidecar(viz, datasets)
    xdmf.write_text(_xdmf_from_sidecar(p, viz, h, origin))
    return xdmf


def write_particles_viewable(h5_path: str | os.PathLike) -> Path:
    """XDMF (no sidecar) for a DEM snapshot; returns the ``.xdmf`` path."""
    p = Path(h5_path)
    xdmf, _ = sidecar_paths(p)
    xdmf.write_text(particles_xdmf(p))
    return xdmf


def write_viewable(h5_path: str | os.PathLike) -> Path:
    """Make one artifact viewable (kind detected from its datasets); returns the XDMF."""
    kind = artifact_kind(h5_path)
    writer = {
        "particles": write_particles_viewable,
        "flow": write_flow_viewable,
        "voxels": write_voxels_viewable,
    }.get(kind)
    if writer is None:
        raise ArtifactError(f"{h5_path}: no ParaView view for this artifact (no positions/"
                            "radii, pressure/velocity or solid/fluid datasets)")
    return writer(h5_path)


def write_stage_viewables(config: Mapping[str, Any], stage: str,
                          paths: Iterable[str | os.PathLike]) -> list[Path]:
    """Sidecars for a stage's fresh artifacts if the workflow config asks for them.

    Parameters
    ----------
    config : mapping
        The workflow config (its top-level ``viewable`` key, see
        :func:`flowup.config.viewable`).
    stage : str
        ``"dem"``, ``"pore"`` or ``"flow"``.
    paths : iterable of path-like
        Artifacts just written by the stage.

    Returns
    -------
    list of Path
        The XDMF files written (empty when the stage's sidecars are off).
    """
    from flowup.config import viewable  # late: flowup.config loads YAML and the schema

    if not viewable(dict(config))[stage]:
        return []
    return [write_viewable(p) for p in paths]


def xdmf_for_artifact(h5_path: str | os.PathLike) -> str:
    """XDMF text for an artifact.

    Particle snapshots need nothing else; for voxel and flow artifacts the sidecar
    ``name.viz.h5`` is (re)written first, as :func:`write_viewable` does.
    """
    kind = artifact_kind(h5_path)
    if kind == "particles":
        return particles_xdmf(h5_path)
    return write_viewable(h5_path).read_text()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="flowup viz",
        description="Write ParaView-readable XDMF sidecars (name.xdmf, name.viz.h5) for DEM "
        "snapshots, voxel geometries and Stokes solves.",
    )
    parser.add_argument("files", nargs="+", help="artifacts (.h5)")
    args = parser.parse_args(argv)
    status = 0
    for f in args.files:
        try:
            print(write_viewable(f))
        except (ArtifactError, OSError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
