"""Readers of 3D binary voxel images (``flowup permeability``).

Supported formats, by suffix (nonzero voxel = solid, zero = fluid):

``.npy``
    A 3D numpy array, bool or integer.
``.raw``
    Headerless binary; needs ``shape`` ``(nx, ny, nz)`` and ``dtype`` (default uint8).
    Read in C order (the last index varies fastest, as written by ``numpy.tofile``); use
    ``order="F"`` for files whose first index varies fastest.
``.tif`` / ``.tiff``
    A multi-page TIFF stack (``tifffile``); the page index is the first array axis.
``.h5`` / ``.hdf5``
    flowup's rule-I voxel artifact (``results/{case}/pore/solid_{snap}.h5``: dataset
    ``solid``, with ``voxel_size`` in m).

Every error is an :class:`ImageError` naming the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMATS = (".npy", ".raw", ".tif", ".tiff", ".h5", ".hdf5")


class ImageError(ValueError):
    """An image cannot be read or is not a usable 3D binary image; names the file."""


@dataclass(frozen=True)
class VoxelImage:
    """A binary voxel image.

    Attributes
    ----------
    solid : numpy.ndarray of bool, 3D
        True = solid.
    path : Path
        Source file.
    voxel_size : float or None
        Voxel edge stored in the file (m, HDF5 artifacts only), else None.
    """

    solid: np.ndarray
    path: Path
    voxel_size: float | None = None

    @property
    def porosity(self) -> float:
        return 1.0 - float(np.count_nonzero(self.solid)) / self.solid.size


def _binary(arr: np.ndarray, path: Path) -> np.ndarray:
    if arr.ndim != 3:
        raise ImageError(f"{path}: need a 3D image, got {arr.ndim}D with shape {arr.shape}")
    if arr.size == 0:
        raise ImageError(f"{path}: the image is empty (shape {arr.shape})")
    if arr.dtype == bool:
        return arr.copy()
    if arr.dtype.kind in "iu":
        return arr != 0
    raise ImageError(
        f"{path}: voxels must be bool or integer (nonzero = solid), got dtype {arr.dtype}"
    )


def parse_shape(text: str) -> tuple[int, int, int]:
    """``"NX,NY,NZ"`` -> ``(nx, ny, nz)``; raises ValueError."""
    try:
        shape = tuple(int(v) for v in text.replace("x", ",").split(","))
    except ValueError:
        raise ValueError(f"shape must be NX,NY,NZ (three integers), got {text!r}") from None
    if len(shape) != 3 or any(s <= 0 for s in shape):
        raise ValueError(f"shape must be three positive integers NX,NY,NZ, got {text!r}")
    return shape  # type: ignore[return-value]


def read_image(
    path: str | os.PathLike,
    shape: tuple[int, int, int] | None = None,
    dtype: str = "uint8",
    order: str = "C",
) -> VoxelImage:
    """Read a 3D binary image (format from the suffix, see the module doc).

    Parameters
    ----------
    path : path-like
        Image file.
    shape : tuple of int, optional
        ``(nx, ny, nz)``, required for ``.raw``.
    dtype : str
        Voxel type of a ``.raw`` file (numpy name, e.g. ``uint8``, ``uint16``, ``<u2``).
    order : {"C", "F"}
        Memory order of a ``.raw`` file.

    Raises
    ------
    ImageError
        Unreadable file, unknown suffix, wrong size or dimension, non-integer voxels.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in FORMATS:
        raise ImageError(f"{p}: unknown image format {suffix!r}; use one of {FORMATS}")
    if not p.is_file():
        raise ImageError(f"{p}: no such file")
    voxel_size = None
    try:
        if suffix == ".npy":
            arr = np.load(p, allow_pickle=False)
        elif suffix == ".raw":
            if shape is None:
                raise ImageError(f"{p}: a .raw image needs --shape NX,NY,NZ")
            dt = np.dtype(dtype)
            if dt.kind not in "iub":
                raise ImageError(f"{p}: dtype {dtype!r} is not an integer type")
            need = int(np.prod(shape)) * dt.itemsize
            have = p.stat().st_size
            if have != need:
                raise ImageError(
                    f"{p}: file has {have} bytes but shape {tuple(shape)} of {dt} needs {need}"
                )
            if order not in ("C", "F"):
                raise ImageError(f"{p}: order must be 'C' or 'F', got {order!r}")
            arr = np.fromfile(p, dtype=dt).reshape(shape, order=order)
        elif suffix in (".tif", ".tiff"):
            import tifffile

            arr = np.asarray(tifffile.imread(p))
        else:
            from flowup.io import ArtifactError
            from flowup.pore.io import read_solid

            try:
                grid = read_solid(p)
            except ArtifactError as exc:
                raise ImageError(
                    f"{p}: not a flowup voxel artifact (needs dataset 'solid' and "
                    f"'voxel_size'): {exc}"
                ) from None
            if len(set(grid.voxel_size)) != 1:
                raise ImageError(f"{p}: voxel_size {list(grid.voxel_size)} is not cubic; "
                                 "images need cubic voxels")
            arr, voxel_size = grid.solid, grid.voxel_size[0]
    except ImageError:
        raise
    except Exception as exc:  # numpy/tifffile raise many types on damaged files
        raise ImageError(f"{p}: cannot read {suffix} image: {exc}") from exc
    return VoxelImage(solid=_binary(np.asarray(arr), p), path=p, voxel_size=voxel_size)


@dataclass(frozen=True)
class SphereInput:
    """Spheres for ``flowup permeability SPHERES --grid N``.

    Attributes
    ----------
    positions : numpy.ndarray, shape (n, 3)
        Centres (the input's length unit).
    radii : numpy.ndarray, shape (n,)
        Radii (same unit), all positive.
    path : Path
        Source file.
    box_lo, box_hi : numpy.ndarray or None
        The DEM box of a snapshot; None for CSV input.
    """

    positions: np.ndarray
    radii: np.ndarray
    path: Path
    box_lo: np.ndarray | None = None
    box_hi: np.ndarray | None = None


def read_spheres(path: str | os.PathLike) -> SphereInput:
    """Read spheres from a CSV with header ``x,y,z,r`` or a flowup DEM snapshot ``.h5``.

    Raises
    ------
    ImageError
        Unknown suffix, unreadable file, missing columns, no sphere, non-finite values or
        a radius ``<= 0``; the message names the file.
    """
    p = Path(path)
    if not p.is_file():
        raise ImageError(f"{p}: no such file")
    suffix = p.suffix.lower()
    lo = hi = None
    if suffix == ".csv":
        import csv

        try:
            with open(p, newline="") as f:
                rows = list(csv.reader(f))
        except (OSError, UnicodeDecodeError) as exc:
            raise ImageError(f"{p}: cannot read the CSV ({exc})") from None
        rows = [r for r in rows if any(c.strip() for c in r)]
        if not rows:
            raise ImageError(f"{p}: empty CSV (need a header x,y,z,r)")
        header = [c.strip().lower() for c in rows[0]]
        missing = [c for c in ("x", "y", "z", "r") if c not in header]
        if missing:
            raise ImageError(f"{p}: missing column(s) {', '.join(missing)} in the header "
                             f"{rows[0]} (need x,y,z,r)")
        cols = [header.index(c) for c in ("x", "y", "z", "r")]
        try:
            data = np.array([[float(r[c]) for c in cols] for r in rows[1:]], dtype=float)
        except (ValueError, IndexError) as exc:
            raise ImageError(f"{p}: a row is not numeric or too short ({exc})") from None
        data = data.reshape(-1, 4)
        pos, rad = data[:, :3], data[:, 3]
    elif suffix in (".h5", ".hdf5"):
        from flowup.dem.snapshot import read_snapshot
        from flowup.io import ArtifactError

        try:
            snap = read_snapshot(p)
        except (ArtifactError, KeyError, OSError) as exc:
            raise ImageError(f"{p}: not a flowup DEM snapshot ({exc})") from None
        pos, rad, lo, hi = snap.positions, snap.radii, snap.box_lo, snap.box_hi
    else:
        raise ImageError(f"{p}: unknown sphere format {suffix!r} (use .csv with header "
                         "x,y,z,r or a DEM snapshot .h5)")
    if rad.size == 0:
        raise ImageError(f"{p}: no sphere")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rad))):
        raise ImageError(f"{p}: non-finite sphere centre or radius")
    if np.any(rad <= 0):
        i = int(np.flatnonzero(rad <= 0)[0])
        raise ImageError(f"{p}: sphere {i} has radius {float(rad[i])!r} (must be > 0)")
    return SphereInput(pos, rad, p, lo, hi)
