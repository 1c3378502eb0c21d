"""Small synthetic geometries for verification tests and benchmarks of the flow solver.

These are test fixtures, not the pore stage: ``flowup.pore`` owns voxelisation, trimming,
padding and connectivity of DEM packings. :func:`inflow_domain` only mimics its output
(fluid padding on the inlet side, inlet-connected fluid) so the solver can be exercised
before that stage exists.
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage as ndi


def overlapping_spheres(
    n: int,
    porosity: float = 0.38,
    mean_diameter: float = 8.5,
    polydispersity: float = 0.1,
    seed: int = 0,
) -> np.ndarray:
    """Solid mask of a random overlapping-sphere packing in an ``n^3`` voxel box.

    Sphere centres are uniform in the box enlarged by one radius; diameters are uniform in
    ``mean_diameter * [1 - polydispersity, 1 + polydispersity]`` (voxels). Spheres are
    added until the porosity (fraction of voxel centres outside every sphere) drops to
    ``porosity``.

    Returns
    -------
    numpy.ndarray of bool, shape (n, n, n)
        True = solid.
    """
    rng = np.random.default_rng(seed)
    solid = np.zeros((n, n, n), dtype=bool)
    r_mean = mean_diameter / 2.0
    vol = (n + 2 * r_mean) ** 3
    mean_v = 4.0 / 3.0 * np.pi * r_mean**3 * (1 + polydispersity**2)  # E[r^3] ~ r^3(1+s^2)
    # Boolean model: porosity = exp(-lambda E[V]); start a little below the target count
    count = int(0.9 * -np.log(porosity) * vol / mean_v)
    grid = np.arange(n) + 0.5

    def stamp(k: int) -> None:
        cs = rng.uniform(-r_mean, n + r_mean, size=(k, 3))
        rs = r_mean * rng.uniform(1 - polydispersity, 1 + polydispersity, size=k)
        for c, r in zip(cs, rs, strict=True):
            lo = np.maximum(np.floor(c - r).astype(int), 0)
            hi = np.minimum(np.ceil(c + r).astype(int) + 1, n)
            if np.any(hi <= lo):
                continue
            dx = (grid[lo[0] : hi[0]] - c[0]) ** 2
            dy = (grid[lo[1] : hi[1]] - c[1]) ** 2
            dz = (grid[lo[2] : hi[2]] - c[2]) ** 2
            inside = dx[:, None, None] + dy[None, :, None] + dz[None, None, :] < r * r
            solid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] |= inside

    stamp(count)
    batch = max(1, count // 200)
    while 1.0 - solid.mean() > porosity:
        stamp(batch)
    return solid


def inflow_domain(solid: np.ndarray, axis: int, pad: int) -> np.ndarray:
    """Fluid mask padded with ``pad`` fluid layers on the inlet side of ``axis`` and
    reduced to the cells face-connected to the inlet (mimics the pore stage)."""
    fluid = ~np.asarray(solid, dtype=bool)
    if pad > 0:
        shape = list(fluid.shape)
        shape[axis] = pad
        fluid = np.concatenate([np.ones(shape, dtype=bool), fluid], axis=axis)
    lab, _ = ndi.label(fluid)
    inlet = np.unique(np.take(lab, 0, axis=axis))
    inlet = inlet[inlet > 0]
    return np.isin(lab, inlet)


def sphere_cell(n: int, radius: float, center: float | None = None) -> np.ndarray:
    """Fluid mask of a periodic cubic cell of ``n^3`` voxels with one sphere of ``radius``
    (voxels) at its centre (voxel-centre rule: a cell is solid iff its centre is inside)."""
    c = n / 2.0 if center is None else center
    x = np.arange(n) + 0.5 - c
    r2 = x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2
    return r2 >= radius * radius


def square_duct_periodic(n: int, length: int = 1) -> np.ndarray:
    """Fluid mask of a periodic square duct of ``n x n`` fluid cells along axis 0 (one solid
    layer closes the cross-section on the high y and z sides; periodicity does the rest)."""
    fluid = np.zeros((length, n + 1, n + 1), dtype=bool)
    fluid[:, :n, :n] = True
    return fluid


def slit_periodic(n: int, lateral: int = 2) -> np.ndarray:
    """Fluid mask of a periodic plane slit: ``n`` fluid cells across axis 2 between solid
    layers (one solid layer, periodic), ``lateral`` cells along axes 0 and 1."""
    fluid = np.ones((lateral, lateral, n + 1), dtype=bool)
    fluid[:, :, n] = False
    return fluid


class PipeSurface:
    """Sub-voxel wall of a circular pipe along axis 0 (for verification of
    ``flow.boundary: subvoxel`` on a wall that does not fit the grid).

    The pipe of ``radius`` (voxels) has its axis at ``(cy, cz)`` in the cross-section of
    a periodic cell; :meth:`fluid` is the cell-centre (rule-I) mask and :meth:`theta` the
    fractional wall distance of :class:`flowup.flow.subvoxel.SphereSurface` (same clips).
    Poiseuille: the flow rate per unit body force is ``pi R^4 / (8 mu)``.
    """

    def __init__(self, shape: tuple[int, int, int], radius: float, cy: float, cz: float,
                 theta_min: float = 0.05, theta_max: float = 1.5):
        self.shape = tuple(int(s) for s in shape)
        self.radius, self.cy, self.cz = float(radius), float(cy), float(cz)
        self.theta_min, self.theta_max = float(theta_min), float(theta_max)

    def fluid(self) -> np.ndarray:
        """Cells whose centre lies inside the pipe."""
        y = np.arange(self.shape[1]) + 0.5 - self.cy
        z = np.arange(self.shape[2]) + 0.5 - self.cz
        inside = y[:, None] ** 2 + z[None, :] ** 2 < self.radius**2
        return np.broadcast_to(inside, self.shape).copy()

    def theta(self, d: int, e: int, sign: int, gshape: tuple[int, int, int]) -> np.ndarray:
        """Fractional distance from the face nodes of component ``d`` to the pipe wall
        along ``sign * e_e`` (``theta_max`` along the axis, ``theta_min`` at nodes outside
        the pipe), clipped."""
        off = [0.5, 0.5, 0.5]
        off[d] = 0.0
        y = np.arange(gshape[1]) + off[1] - self.cy
        z = np.arange(gshape[2]) + off[2] - self.cz
        yy, zz = np.meshgrid(y, z, indexing="ij")
        out = np.full(gshape[1:], self.theta_max)
        if e in (1, 2):
            along, across = (yy, zz) if e == 1 else (zz, yy)
            h2 = self.radius**2 - across**2
            ok = (h2 > 0) & (along**2 + across**2 < self.radius**2)
            wall = np.sqrt(np.where(ok, h2, 0.0))
            dist = np.where(ok, sign * wall - along if sign > 0 else along + wall, np.inf)
            out = np.where(ok, np.minimum(dist, self.theta_max), self.theta_max)
        # nodes in the solid (faces of cut cells, flowup.flow.cutcell): the wall at the
        # node, as SphereSurface does for nodes inside a sphere
        out = np.where(yy**2 + zz**2 < self.radius**2, out, 0.0)
        out = np.clip(out, self.theta_min, self.theta_max)
        return np.broadcast_to(out, gshape).astype(np.float32)

    def cut_cells(self, samples: int = 4, phi_min: float = 0.1,
                  aperture_min: float = 0.05, face_weights: str = "midpoint",
                  solid_faces: str = "closed"):
        """Sampled fluid fractions of the cells and faces inside the pipe, as
        :func:`flowup.flow.cutcell.cut_cells` gives them for spheres (periodic cell:
        ``n_d`` faces along ``d``; ``solid_faces="closed"``: the faces whose centre lies
        outside the pipe are closed)."""
        from flowup.flow.cutcell import CutCells, check_solid_faces

        s = int(samples)
        sub = (np.arange(s) + 0.5) / s

        def inside(y: np.ndarray, z: np.ndarray) -> np.ndarray:
            return (y - self.cy) ** 2 + (z - self.cz) ** 2 < self.radius**2

        n0, n1, n2 = self.shape
        y = (np.arange(n1)[:, None] + sub[None, :]).reshape(-1)  # s samples per cell
        z = (np.arange(n2)[:, None] + sub[None, :]).reshape(-1)
        cross = inside(y[:, None], z[None, :]).reshape(n1, s, n2, s).mean(axis=(1, 3))
        on_y = inside(np.arange(n1)[:, None], z[None, :]).reshape(n1, n2, s).mean(axis=2)
        on_z = inside(y[:, None], np.arange(n2)[None, :]).reshape(n1, s, n2).mean(axis=1)
        volume = np.broadcast_to(cross, self.shape).astype(np.float32)
        aps = tuple(np.broadcast_to(a, self.shape).astype(np.float32)
                    for a in (cross, on_y, on_z))
        closed = None
        if check_solid_faces(solid_faces) == "closed":
            centre_y = (np.arange(n1) + 0.5, np.arange(n1), np.arange(n1) + 0.5)
            centre_z = (np.arange(n2) + 0.5, np.arange(n2) + 0.5, np.arange(n2))
            closed = tuple(np.broadcast_to((yc[:, None] - self.cy) ** 2
                                           + (zc[None, :] - self.cz) ** 2 > self.radius**2,
                                           self.shape).copy()
                           for yc, zc in zip(centre_y, centre_z, strict=True))
        return CutCells(volume, aps, phi_min, aperture_min, face_weights, closed)


def grid_shifts(count: int) -> np.ndarray:
    """``count`` well-spread sub-voxel shifts in [0, 1)^3 (a 3D Kronecker sequence), the
    first (0, 0, 0): grid placements of a geometry for convergence studies.

    >>> grid_shifts(3).round(3).tolist()
    [[0.0, 0.0, 0.0], [0.819, 0.671, 0.55], [0.638, 0.342, 0.099]]
    """
    g = 1.2207440846  # the plastic number generalised to 3D (R3 sequence)
    step = 1.0 / np.array([g, g**2, g**3])
    return np.mod(np.arange(count)[:, None] * step[None, :], 1.0)
