"""Rule I voxelization of a sphere packing (paper §3.1, eq. 7).

A cell is solid iff its centre lies in (or on) at least one sphere. The voxel grid covers
the DEM box given by its inner wall faces ``box_lo``, ``box_hi``.

Voxel box (decision, see ``docs/pore.md``)
------------------------------------------
The paper partitions a cube ``[0, L]^3`` into ``N^3`` cells of edge ``h = L/N``. After
oedometric loading the DEM box is no longer a cube (the height shrinks, the lateral edges
stay), so flowup keeps the voxels **isotropic**: ``h = max(box_hi - box_lo) / N`` (the
longest edge, i.e. the lateral edge under oedometric loading, gets exactly ``N = grid_n``
cells) and every other edge gets ``round(extent / h)`` cells (half rounded up). For a
cubic box this is exactly the paper's ``N^3`` grid with ``h = L/N``; because the lateral
edge is constant under zero lateral strain, ``h`` is the same for all load levels of a
case and the snapshots differ only by their geometry, never by their resolution.

Anchoring (``anchor``, config ``pore.grid_anchor``)
--------------------------------------------------
A shorter edge is in general not a whole number of cells: ``extent = n h + slip`` with
``|slip| <= h/2``. ``anchor="walls"`` puts the misfit in the *middle* of the box:
the lower ``n // 2`` cells are laid from the low wall up, the other cells from the high wall
down, so both walls lie exactly on cell faces and the two parts meet at a *seam* at
mid-height where the upper part is shifted by ``slip`` (a slab of ``|slip|`` of the packing
is skipped, ``slip > 0``, or sampled twice, ``slip < 0``). The trim of ``t`` cells then cuts
exactly ``t h`` from every actual wall, and as a wall moves the sample never gains or loses
cells of the void-rich layer next to it (what it gains or loses is a bulk layer at the
seam), so the trimmed porosity varies smoothly with load. But at the quick resolution the
seam disturbs the flow: where the upper part skips a slab (``slip`` near ``+h/2``) the
conductivity across the seam drops by up to 6-8 % (measured, ``docs/pore.md``).
``anchor="centre"`` (default) is the uniform grid centred on the box, deviating from a
shorter wall by ``< h/2``; it makes the trimmed porosity jump by ~0.005 at the quick
resolution whenever ``round(extent / h)`` changes. Neither removes the artefact from both
porosity and conductivity: that needs per-axis spacing in the flow solver.

Per-axis spacing (``spacing="per-axis"``, config ``pore.spacing``)
------------------------------------------------------------------
The paper's §3 grid: every edge gets ``N = grid_n`` cells, ``h_d = extent_d / N`` (the
cells are boxes ``h_x x h_y x h_z``, equal only for a cubic box). Both walls of every axis
lie on cell faces, there is no seam, and as a wall moves every cell moves with it by a
fraction of the travel: the grid, and with it the trimmed sample (``t`` cells = ``t h_d``
from every wall), changes continuously with the box. Under oedometric loading
``h_x = h_y`` stay constant and ``h_z`` shrinks with the height (by ~3 % at 1000 kPa);
the flow solver and the upscaling take the three edges (``docs/pore.md``). ``anchor``
does not apply (there is no misfit to place).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: stencil entries per vectorised chunk (a few MB per temporary: fits the caches)
_CHUNK_ENTRIES = 1 << 18
#: grid placements of :func:`voxel_grid`
GRID_ANCHORS = ("walls", "centre")
#: cell shapes of :func:`voxel_grid` (``pore.spacing``)
SPACINGS = ("cubic", "per-axis")


def edges(voxel_size: float | tuple[float, float, float] | np.ndarray
          ) -> tuple[float, float, float]:
    """``(h_x, h_y, h_z)`` of a voxel size given as one number (cubes) or one per axis.

    Raises
    ------
    ValueError
        If it is neither one number nor three, or not positive and finite.
    """
    h = np.asarray(voxel_size, dtype=float).reshape(-1)
    if h.size == 1:
        h = np.repeat(h, 3)
    if h.size != 3 or not (np.all(np.isfinite(h)) and np.all(h > 0)):
        raise ValueError(f"voxel_size must be one positive number or one per axis, got "
                         f"{voxel_size!r}")
    return tuple(float(x) for x in h)  # type: ignore[return-value]


def round_half_up(x: float) -> int:
    """Nearest integer with halves rounded up (``round`` in Python rounds halves to even)."""
    return int(np.floor(x + 0.5))


@dataclass(frozen=True)
class VoxelGrid:
    """A voxel grid, uniform or with one seam per axis (module docstring).

    Attributes
    ----------
    shape : tuple of int
        Cells per axis ``(nx, ny, nz)``.
    voxel_size : tuple of 3 float
        Cell edges ``(h_x, h_y, h_z)``, m (a single number given is used on every axis).
    origin : tuple of float
        Lower corner of cell ``(0, 0, 0)``, m.
    seam : tuple of int
        Per axis, index of the first cell of the upper part (``shape[axis]``: no seam,
        the axis is uniform). Default: no seam on any axis.
    slip : tuple of float
        Per axis, shift of the upper part against a uniform continuation of the lower
        part, m (``|slip| <= h/2``; 0 without a seam).
    """

    shape: tuple[int, int, int]
    voxel_size: tuple[float, float, float]
    origin: tuple[float, float, float]
    seam: tuple[int, int, int] | None = None
    slip: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "voxel_size", edges(self.voxel_size))
        if self.seam is None:
            object.__setattr__(self, "seam", tuple(int(n) for n in self.shape))
        seam, slip = self.seam, self.slip
        if len(seam) != 3 or len(slip) != 3:  # type: ignore[arg-type]
            raise ValueError(f"seam {seam} and slip {slip} need one entry per axis")
        for a in range(3):
            if not 0 <= int(seam[a]) <= int(self.shape[a]):  # type: ignore[index]
                raise ValueError(f"seam {seam} outside the grid {self.shape}")
            if abs(float(slip[a])) > 0.5 * self.voxel_size[a] * (1 + 1e-9):
                raise ValueError(f"|slip| must be <= voxel_size/2, got {slip}")

    @property
    def extent(self) -> np.ndarray:
        """Physical edges covered by the grid ``shape * voxel_size + slip``, m."""
        return (np.asarray(self.shape, dtype=float) * np.asarray(self.voxel_size)
                + np.asarray(self.slip))

    def parts(self, axis: int) -> list[tuple[int, int, float]]:
        """Uniform parts along ``axis``: ``(first cell, end cell, lower corner [m])``."""
        n, k = int(self.shape[axis]), int(self.seam[axis])  # type: ignore[index]
        lower = (0, k, float(self.origin[axis]))
        if k >= n:
            return [lower]
        upper = self.origin[axis] + k * self.voxel_size[axis] + self.slip[axis]
        return [lower, (k, n, float(upper))] if k > 0 else [(0, n, float(upper))]

    def cell_centres(self, axis: int) -> np.ndarray:
        """Centre coordinates of the cells along ``axis``, m."""
        return np.concatenate(
            [o + (np.arange(stop - start) + 0.5) * self.voxel_size[axis]
             for start, stop, o in self.parts(axis)]
        )


def voxel_grid(
    box_lo: ArrayLike, box_hi: ArrayLike, grid_n: int, anchor: str = "centre",
    spacing: str = "cubic",
) -> VoxelGrid:
    """The voxel grid over a DEM box.

    Parameters
    ----------
    box_lo, box_hi : array_like, shape (3,)
        Inner wall faces of the DEM box, m.
    grid_n : int
        Cells along the longest edge (``pore.grid_n``).
    anchor : {"walls", "centre"}
        ``"centre"`` (default): uniform grid centred on the box; ``"walls"``: both walls of
        every axis lie on cell faces, the misfit of an edge that is not a whole number of
        cells goes into a seam at mid-edge. See the module docstring. Cubic cells only.
    spacing : {"cubic", "per-axis"}
        ``"cubic"`` (default): cubes of edge ``max(box_hi - box_lo) / grid_n``, the other
        edges get ``round(extent / h)`` cells (at least 1); ``"per-axis"``: ``grid_n``
        cells on every edge, ``h_d = extent_d / grid_n``, origin ``box_lo``.

    Returns
    -------
    VoxelGrid
    """
    if anchor not in GRID_ANCHORS:
        raise ValueError(f"anchor must be one of {GRID_ANCHORS}, got {anchor!r}")
    if spacing not in SPACINGS:
        raise ValueError(f"spacing must be one of {SPACINGS}, got {spacing!r}")
    lo = np.asarray(box_lo, dtype=float).reshape(3)
    hi = np.asarray(box_hi, dtype=float).reshape(3)
    ext = hi - lo
    if not np.all(np.isfinite(ext)) or np.any(ext <= 0):
        raise ValueError(f"box_hi - box_lo must be positive, got {ext.tolist()}")
    if int(grid_n) < 1:
        raise ValueError(f"grid_n must be positive, got {grid_n}")
    if spacing == "per-axis":
        n = int(grid_n)
        return VoxelGrid(shape=(n, n, n), voxel_size=tuple(float(e) / n for e in ext),
                         origin=tuple(float(o) for o in lo))
    h = float(ext.max()) / int(grid_n)
    shape = tuple(max(1, round_half_up(e / h)) for e in ext)
    if anchor == "centre":
        origin = 0.5 * (lo + hi) - 0.5 * np.asarray(shape) * h
        return VoxelGrid(shape=shape, voxel_size=h, origin=tuple(float(o) for o in origin))
    seam, slip = [], []
    for n, e in zip(shape, ext, strict=True):
        misfit = float(e - n * h)
        # an edge that is a whole number of cells (the longest one) stays uniform
        uniform = abs(misfit) <= 1e-9 * h or n < 2
        seam.append(n if uniform else n // 2)
        slip.append(0.0 if uniform else misfit)
    return VoxelGrid(
        shape=shape, voxel_size=h, origin=tuple(float(o) for o in lo),
        seam=tuple(seam), slip=tuple(slip),  # type: ignore[arg-type]
    )


def voxelize(positions: ArrayLike, radii: ArrayLike, grid: VoxelGrid) -> np.ndarray:
    """Rule I (eq. 7): ``solid[i, j, k]`` iff the centre of cell ``(i, j, k)`` is in a sphere.

    Vectorised stamping: every sphere visits a cubic stencil of cells around its centre
    (spheres grouped by stencil size, processed in chunks); no Python loop over voxels or
    spheres. Spheres (partly) outside the grid are clipped.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Sphere centres, m.
    radii : array_like, shape (n,)
        Sphere radii, m.
    grid : VoxelGrid
        The grid (see :func:`voxel_grid`).

    Returns
    -------
    numpy.ndarray of bool, shape ``grid.shape``
        True for solid cells. A centre exactly on a sphere surface counts as solid.

    Examples
    --------
    One sphere of radius 0.3 mm in the middle of a 1 mm box on a 10^3 grid (6 voxels per
    diameter): 136 cell centres fall inside it, so the grid porosity is 0.864 where the
    exact one is 1 - 4/3 pi 0.3^3 = 0.887 (rule I at this resolution):

    >>> import numpy as np
    >>> grid = voxel_grid([0, 0, 0], [1e-3, 1e-3, 1e-3], 10)
    >>> grid.shape, grid.voxel_size
    ((10, 10, 10), (0.0001, 0.0001, 0.0001))
    >>> solid = voxelize([[5e-4, 5e-4, 5e-4]], [3e-4], grid)
    >>> int(solid.sum()), round(1 - float(solid.mean()), 3)
    (136, 0.864)
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 3)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    if pos.shape[0] != rad.shape[0]:
        raise ValueError(f"{pos.shape[0]} positions but {rad.shape[0]} radii")
    if np.any(~np.isfinite(pos)) or np.any(~np.isfinite(rad)) or np.any(rad < 0):
        raise ValueError("positions and radii must be finite, radii non-negative")
    parts = [grid.parts(a) for a in range(3)]
    if all(len(p) == 1 for p in parts):
        return _voxelize_uniform(pos, rad, grid)
    # a grid with seams is stamped block by block, each block a uniform grid
    solid = np.zeros(tuple(int(s) for s in grid.shape), dtype=bool)
    for (i0, i1, ox), (j0, j1, oy), (k0, k1, oz) in itertools.product(*parts):
        block = VoxelGrid((i1 - i0, j1 - j0, k1 - k0), grid.voxel_size, (ox, oy, oz))
        solid[i0:i1, j0:j1, k0:k1] = _voxelize_uniform(pos, rad, block)
    return solid


def _voxelize_uniform(pos: np.ndarray, rad: np.ndarray, grid: VoxelGrid) -> np.ndarray:
    """Rule I on a uniform grid (validated inputs), see :func:`voxelize`."""
    shape = tuple(int(s) for s in grid.shape)
    hv = np.asarray(grid.voxel_size, dtype=float)
    solid = np.zeros(shape, dtype=bool)
    flat = solid.reshape(-1)
    # sphere centres and radii in cell-centre index units (the centre of cell i is at i)
    rel = (pos - np.asarray(grid.origin)) / hv - 0.5
    rr = rad[:, None] / hv  # (n, 3): the radius in cells of each axis
    # drop spheres that cannot reach any cell centre
    reach = np.all((rel + rr >= 0) & (rel - rr <= np.asarray(shape) - 1), axis=1)
    rel, rr, pos, rad = rel[reach], rr[reach], pos[reach], rad[reach]
    if rel.size == 0:
        return solid
    # first cell centre inside each sphere's extent, per axis; an interval of length 2 rr
    # holds at most floor(2 rr) + 1 integers, so that many cells from `first` suffice
    # (a tiny slack keeps cells whose centre is within rounding of the surface; the exact
    # test below, in metres, decides)
    first = np.ceil(rel - rr - 1e-9).astype(np.int64)
    # one stencil width for all axes (the widest), so that the stencil stays a cube
    width_of = np.floor(2.0 * rr.max(axis=1) + 2e-9).astype(np.int64) + 1
    origin = [float(o) for o in grid.origin]
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    itype = np.int32 if solid.size < 2**31 else np.int64
    for width in np.unique(width_of):
        sel = np.flatnonzero(width_of == width)
        off = np.arange(width, dtype=np.int64)
        per_chunk = max(1, _CHUNK_ENTRIES // width**3)
        for start in range(0, sel.size, per_chunk):
            idx = sel[start : start + per_chunk]
            c, r, x = first[idx], rad[idx], pos[idx]
            d2 = np.zeros((idx.size, width, width, width))
            lin = np.zeros((idx.size, width, width, width), dtype=itype)
            for a in range(3):
                cells = c[:, a, None] + off[None, :]  # (k, width)
                # same float expression as VoxelGrid.cell_centres: bitwise-reproducible
                dist2 = (origin[a] + (cells + 0.5) * hv[a] - x[:, a, None]) ** 2
                dist2[(cells < 0) | (cells >= shape[a])] = np.inf  # clipped at the grid
                view = [slice(None), None, None, None]
                view[a + 1] = slice(None)
                d2 += dist2[tuple(view)]
                lin += (np.clip(cells, 0, shape[a] - 1) * strides[a]).astype(itype)[tuple(view)]
            flat[lin[d2 <= (r * r)[:, None, None, None]]] = True
    return solid


def voxelize_reference(positions: ArrayLike, radii: ArrayLike, grid: VoxelGrid) -> np.ndarray:
    """Straightforward per-sphere stamping over each bounding box (tests, benchmarks).

    Same rule and result as :func:`voxelize`; one small numpy operation per sphere.
    """
    pos = np.asarray(positions, dtype=float).reshape(-1, 3)
    rad = np.asarray(radii, dtype=float).reshape(-1)
    solid = np.zeros(grid.shape, dtype=bool)
    centres = [grid.cell_centres(a) for a in range(3)]
    h = grid.voxel_size
    for p, r in zip(pos, rad, strict=True):
        rel = [(p[a] - grid.origin[a]) / h[a] for a in range(3)]
        # one cell of slack: a seam shifts the upper cells by up to h/2
        lo = [max(0, int(np.floor(rel[a] - r / h[a])) - 1) for a in range(3)]
        hi = [min(grid.shape[a], int(np.ceil(rel[a] + r / h[a])) + 2) for a in range(3)]
        if any(hi[a] <= lo[a] for a in range(3)):
            continue
        dx = (centres[0][lo[0] : hi[0]] - p[0]) ** 2
        dy = (centres[1][lo[1] : hi[1]] - p[1]) ** 2
        dz = (centres[2][lo[2] : hi[2]] - p[2]) ** 2
        ball = dx[:, None, None] + dy[None, :, None] + dz[None, None, :] <= r * r
        solid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] |= ball
    return solid
