"""Per-axis voxel spacing (pore.spacing: per-axis, docs/pore.md §1): the anisotropic MAC
operators against analytic solutions, cubic vs per-axis cells over the same geometry, and
the rule-I porosity of a packing as its box height moves."""

from __future__ import annotations

import numpy as np
import pytest

from flowup.flow import mac, solve_periodic, solve_stokes
from flowup.flow.cutcell import cut_cells
from flowup.flow.subvoxel import SphereSurface, sphere_fluid
from flowup.pore import pore_geometry, voxel_grid, voxelize
from flowup.upscale import darcy_averages
from flowup.upscale.hybge import hybge_averages


def duct_mean_velocity(wy: float, wz: float, terms: int = 200) -> float:
    """Mean velocity of fully developed flow in a wy x wz rectangular duct per unit
    pressure gradient and viscosity (series solution, e.g. White, Viscous Fluid Flow)."""
    a, b = 0.5 * min(wy, wz), 0.5 * max(wy, wz)
    n = np.arange(1, 2 * terms, 2, dtype=float)
    s = np.sum(np.tanh(n * np.pi * b / (2 * a)) / n**5)
    q = 4 * b * a**3 / 3 * (1 - 192 * a / (np.pi**5 * b) * s)
    return q / (4 * a * b)


def duct_cell(ny: int, nz: int) -> np.ndarray:
    """Periodic cell (2 cells along x) of a duct: one solid layer at y = 0 and at z = 0,
    so the duct is (ny - 1) x (nz - 1) cells wide."""
    fluid = np.ones((2, ny, nz), dtype=bool)
    fluid[:, 0, :] = False
    fluid[:, :, 0] = False
    return fluid


def duct_error(n: int, wy: float, wz: float, hx: float) -> float:
    """Relative error of the duct's mean velocity on n x n cells across (h_y != h_z)."""
    hy, hz = wy / n, wz / n
    fluid = duct_cell(n + 1, n + 1)
    r = solve_periodic(fluid, 0, voxel_size=(hx, hy, hz), tol=1e-12)
    assert r.converged
    u = r.velocity[0][0][fluid[0]].mean()
    return u / duct_mean_velocity(wy, wz) - 1.0


def test_spacing_ratios_unit_volume():
    h0, r = mac.spacing_ratios((1e-4, 1e-4, 0.97e-4))
    assert np.prod(r) == pytest.approx(1.0) and h0 * r[2] == pytest.approx(0.97e-4)
    assert mac.spacing_ratios(2e-5) == (2e-5, (1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="product 1"):
        mac.assemble(np.ones((3, 3, 3), bool), 0, spacing=(1.0, 1.0, 0.9))


def test_plane_poiseuille_anisotropic_exact_in_the_cross_direction():
    # slit between walls normal to z (flow along x): the staircase (reflect) error depends
    # only on the cells across the slit; h_x and h_y must not enter at all
    n = 8
    fluid = np.ones((3, 2, n + 1), dtype=bool)
    fluid[:, :, 0] = False
    ref = solve_periodic(fluid, 0, voxel_size=0.1, tol=1e-12)
    aniso = solve_periodic(fluid, 0, voxel_size=(0.13, 0.071, 0.1), tol=1e-12)
    np.testing.assert_allclose(aniso.velocity[0], ref.velocity[0], rtol=1e-8, atol=1e-14)
    # velocity scales with h_z^2 at fixed cells (exactly: the same discrete problem)
    narrow = solve_periodic(fluid, 0, voxel_size=(0.13, 0.071, 0.05), tol=1e-12)
    np.testing.assert_allclose(narrow.velocity[0], 0.25 * ref.velocity[0], rtol=1e-8,
                               atol=1e-14)
    w = n * 0.1
    u = ref.velocity[0][0, 0, 1:]
    assert u.mean() == pytest.approx(w**2 / 12, rel=0.05)  # staircase O(h^2), measured 3 %


def test_rectangular_duct_anisotropic_cells_second_order():
    # a 1 x 1.5 duct on n x n cells: h_z = 1.5 h_y (far more anisotropic than the ~3 % of
    # the oedometric grid); the error must fall as h^2
    errs = [duct_error(n, 1.0, 1.5, hx=0.2) for n in (6, 12, 24)]
    orders = np.log2(np.abs(np.asarray(errs[:-1]) / np.asarray(errs[1:])))
    assert abs(errs[-1]) < 0.01, errs
    assert np.all(orders > 1.8) and np.all(orders < 2.3), (errs, orders)
    # the same duct in cubic cells (6 x 9, h = 1/6): error of the same size
    hy = 1.0 / 6
    fluid = duct_cell(7, 10)
    r = solve_periodic(fluid, 0, voxel_size=hy, tol=1e-12)
    cubic = r.velocity[0][0][fluid[0]].mean() / duct_mean_velocity(1.0, 1.5) - 1.0
    assert abs(cubic) == pytest.approx(abs(errs[0]), rel=0.5)


def test_inflow_duct_anisotropic_matches_periodic():
    # inflow mode along y through a duct whose cross-section has h_x != h_z: the developed
    # section (mean velocity over the cross-section, gradient of the section means)
    # reproduces the periodic duct of the same cross-section
    hx, hy, hz = 0.9e-4, 1.2e-4, 1.1e-4
    nx, nz, ny = 9, 7, 48
    r = solve_stokes(np.ones((nx, ny, nz), dtype=bool), 1, voxel_size=(hx, hy, hz),
                     viscosity=1e-3, tol=1e-11)
    assert r.converged
    i1, i2 = ny // 3, 2 * ny // 3
    dpdy = (np.nanmean(r.pressure[:, i2]) - np.nanmean(r.pressure[:, i1])) / ((i2 - i1) * hy)
    k_inflow = r.velocity[1][:, ny // 2].mean() / -dpdy
    per = np.ones((nx + 1, 2, nz + 1), dtype=bool)
    per[0] = False
    per[:, :, 0] = False
    rp = solve_periodic(per, 1, voxel_size=(hx, hy, hz), viscosity=1e-3, tol=1e-12)
    k_per = rp.velocity[1][:, 0][per[:, 0]].mean() / rp.driving
    assert k_inflow == pytest.approx(k_per, rel=2e-4)
    # and both are the analytic duct within the staircase error at 7-9 cells across
    # (measured +6 %; the order-2 convergence is tested above)
    k_exact = duct_mean_velocity(nx * hx, nz * hz) / 1e-3
    assert k_per == pytest.approx(k_exact, rel=0.08)


def test_subvoxel_theta_anisotropic_matches_ray_casting():
    # wall distances along each axis from every face node to the first sphere surface
    # ahead, by brute-force ray casting in physical coordinates
    rng = np.random.default_rng(1)
    sp = (1.1, 0.95, 1 / (1.1 * 0.95))
    shape = (12, 13, 11)
    cphys = rng.uniform(3, 8, (4, 3))
    rad = rng.uniform(1.0, 2.5, 4)
    surf = SphereSurface(cphys / np.asarray(sp), rad, shape, spacing=sp, theta_max=1.5)
    for d in range(3):
        gshape = list(shape)
        gshape[d] += 1
        off = np.full(3, 0.5)
        off[d] = 0.0
        idx = np.stack(np.meshgrid(*[np.arange(g) for g in gshape], indexing="ij"), -1)
        x = (idx.reshape(-1, 3) + off) * np.asarray(sp)
        rel = cphys[None] - x[:, None, :]  # (nodes, spheres, 3)
        inside = ((rel**2).sum(-1) < rad**2).any(1)
        for e in range(3):
            for sg in (-1, 1):
                th = surf.theta(d, e, sg, tuple(gshape)).reshape(-1).astype(float)
                b = sg * rel[..., e]
                disc = rad**2 - ((rel**2).sum(-1) - rel[..., e] ** 2)
                t_in = b - np.sqrt(np.maximum(disc, 0.0))
                t_in = np.where((disc > 0) & (t_in >= 0), t_in, np.inf).min(axis=1) / sp[e]
                want = np.clip(np.where(np.isinf(t_in), 1.5, t_in), 0.05, 1.5)
                np.testing.assert_allclose(th[~inside], want[~inside], atol=1e-6)


BOX = np.array([1.0, 1.0, 0.875])


def periodic_packing_K(n: tuple[int, int, int], boundary: str) -> np.ndarray:
    """K_xx, K_zz (mu = 1) of six spheres of radius 0.2 in the periodic cell BOX on ``n``
    cells (cubic when ``BOX / n`` is)."""
    rng = np.random.default_rng(7)
    centres = rng.uniform(0, 1, (6, 3)) * BOX
    h = BOX / np.asarray(n)
    h0, rs = mac.spacing_ratios(tuple(h))
    c, r = centres / h, np.full(6, 0.2 / h0)
    fluid = sphere_fluid(c, r, n, periodic=True, spacing=rs)
    opts = {}
    if boundary in ("subvoxel", "cutcell"):
        opts["surface"] = SphereSurface(c, r, n, periodic=True, spacing=rs)
    if boundary == "cutcell":
        opts["cut"] = cut_cells(opts["surface"])
        fluid = opts["cut"].fluid
    ks = []
    for d in (0, 2):
        res = solve_periodic(fluid, d, voxel_size=tuple(h), tol=1e-10, **opts)
        assert res.converged
        u = np.take(res.velocity[d], np.arange(n[d]), axis=d)
        ks.append(u.sum() / fluid.size / res.driving)
    return np.asarray(ks)


@pytest.mark.parametrize("boundary", ["staircase", "subvoxel", "cutcell"])
def test_packing_K_cubic_vs_per_axis_within_discretisation_error(boundary):
    # the same periodic packing in cubic cells (16 x 16 x 14, h = 1/16) and in per-axis
    # cells (16 x 16 x 16, h_z = 0.875/16 = 0.875 h_x): K differs between the two by less
    # than the discretisation error (cubic 16 -> 32); on the finer pair by less than a
    # third of it. Measured: staircase 0.1 % / 0.02 % (disc. 3.6 %), subvoxel 0.7 % /
    # 0.04 % (disc. 2.4 %), cutcell (fractions sampled on the per-axis cells) 0.6 % /
    # 0.13 % (disc. 2.6 %)
    cubic, per_axis = (periodic_packing_K(n, boundary) for n in ((16, 16, 14), (16, 16, 16)))
    cubic2, per_axis2 = (periodic_packing_K(n, boundary) for n in ((32, 32, 28), (32, 32, 32)))
    disc = np.abs(cubic - cubic2)
    assert np.all(np.abs(per_axis - cubic) < disc), (cubic, per_axis, cubic2)
    assert np.all(np.abs(per_axis2 - cubic2) < disc / 3), (cubic2, per_axis2, disc)


def _packing(seed: int = 4, n: int = 90):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 1.0, (n, 3)), rng.uniform(0.07, 0.11, n)


def _place(u: np.ndarray, rad: np.ndarray, top: float) -> np.ndarray:
    # spheres kept off the walls (a void-rich layer at each wall, as in the DEM box), the
    # heights follow the top wall affinely (a compaction): the porosity changes smoothly
    ext = np.array([1.0, 1.0, top])
    return rad[:, None] + u * (ext - 2 * rad[:, None])


def _trimmed(u, rad, top, spacing, grid_n=32):
    grid = voxel_grid([0, 0, 0], [1.0, 1.0, top], grid_n, spacing=spacing)
    solid = voxelize(_place(u, rad, top), rad, grid)
    return pore_geometry(solid, 2, 1 / grid_n, 0.05, grid_n=grid_n).porosity["trimmed"]


def _exact_trimmed(u, rad, top, grid_n=32, fine=8):
    # the physical trim box [h_d, L_d - h_d] (one per-axis cell off every wall) on a grid
    # `fine` times finer: the porosity the voxelization should follow
    lo = np.array([1.0, 1.0, top]) / grid_n
    grid = voxel_grid(lo, np.array([1.0, 1.0, top]) - lo, (grid_n - 2) * fine,
                      spacing="per-axis")
    return 1.0 - voxelize(_place(u, rad, top), rad, grid).mean()


def test_trimmed_porosity_continuous_in_box_height():
    # the top wall moves down by 0.04 (1.3 cells) in 24 steps: the per-axis grid's trimmed
    # porosity follows the exact steps (-0.00037..-0.00039 each) to within 0.00024
    # (measured); the cubic grid jumps by ~0.009 where round(L_z / h) changes
    u, rad = _packing()
    tops = np.linspace(0.985, 0.945, 25)
    exact = np.diff([_exact_trimmed(u, rad, t) for t in tops])
    per_axis = np.diff([_trimmed(u, rad, t, "per-axis") for t in tops])
    cubic = np.diff([_trimmed(u, rad, t, "cubic") for t in tops])
    err_per = np.abs(per_axis - exact).max()
    err_cub = np.abs(cubic - exact).max()
    assert err_per < np.abs(exact).min(), (err_per, exact)
    assert err_cub > 10 * err_per, (err_cub, err_per)


def test_per_axis_grid_has_N_cells_per_edge_walls_on_faces():
    g = voxel_grid([1.0, 1.0, 1.0], [2.0, 2.0, 1.934], 50, spacing="per-axis")
    assert g.shape == (50, 50, 50)
    assert g.voxel_size == pytest.approx((0.02, 0.02, 0.934 / 50))
    zc = g.cell_centres(2)
    assert zc[0] - g.voxel_size[2] / 2 == pytest.approx(1.0)
    assert zc[-1] + g.voxel_size[2] / 2 == pytest.approx(1.934)
    with pytest.raises(ValueError, match="spacing"):
        voxel_grid([0, 0, 0], [1, 1, 1], 8, spacing="isotropic")


@pytest.mark.parametrize("formula", ["eq19", "hybge-flow3d"])
def test_upscaling_averages_use_the_edge_of_each_axis(formula):
    # a linear pressure p = -g . x (physical coordinates of the cell centres) and a uniform
    # velocity: eq. 19 returns grad p = -g on every axis, whatever the cell edges;
    # HybGe-Flow3D's dX (half the inset length, not the centroid distance) is not exact
    # for it, but the same field in cell units (g_d h_d per cell, h = 1) gives the same
    # result divided by h_m: each axis uses its own edge
    h = np.array([1.0e-4, 0.8e-4, 1.3e-4])
    shape = (10, 12, 9)
    g = np.array([2.0, -3.0, 5.0])
    x = [(np.arange(n) + 0.5) * hd for n, hd in zip(shape, h, strict=True)]
    p = -(g[0] * x[0][:, None, None] + g[1] * x[1][None, :, None] + g[2] * x[2][None, None, :])
    vel = tuple(np.full([n + (d == k) for k, n in enumerate(shape)], 1e-3 * (d + 1))
                for d in range(3))
    fluid = np.ones(shape, dtype=bool)
    if formula == "eq19":
        box = tuple(slice(1, n - 1) for n in shape)
        avg = darcy_averages(p, vel, fluid, tuple(h), box)
        np.testing.assert_allclose(avg.pressure_gradient, -g, rtol=1e-10)
    else:
        avg = hybge_averages(p, vel, fluid, tuple(h), inset=0.1)
        unit = hybge_averages(p, vel, fluid, 1.0, inset=0.1)
        np.testing.assert_allclose(avg.pressure_gradient, unit.pressure_gradient / h,
                                   rtol=1e-12)
        np.testing.assert_allclose(avg.pressure_gradient, -g, rtol=0.15)
    np.testing.assert_allclose(avg.velocity, [1e-3, 2e-3, 3e-3], rtol=1e-12)


def test_readers_accept_the_old_scalar_voxel_size_or_fail_clearly(tmp_path):
    from flowup.io import ArtifactError, read_artifact, write_artifact
    from flowup.pore.io import read_fluid, read_solid, voxel_size_of

    solid = np.zeros((4, 4, 3), dtype=bool)
    old = write_artifact(tmp_path / "solid_old.h5",
                         {"solid": (solid, "bool"), "voxel_size": (2e-5, "m"),
                          "origin": (np.zeros(3), "m")})
    assert read_solid(old).voxel_size == (2e-5, 2e-5, 2e-5)
    # flow artifacts of before kept voxel_size as a root attribute
    art = write_artifact(tmp_path / "stokes_old.h5", {"fluid": (~solid, "bool")},
                         attrs={"voxel_size": 3e-5})
    assert voxel_size_of(read_artifact(art)) == (3e-5, 3e-5, 3e-5)
    bad = write_artifact(tmp_path / "fluid_bad.h5",
                         {"fluid": (~solid, "bool"), "voxel_size": (np.ones(2), "m"),
                          "origin": (np.zeros(3), "m")},
                         attrs={"axis": 0, "trim_cells": 1, "pad_cells": 1})
    with pytest.raises(ArtifactError, match="fluid_bad.h5.*voxel_size"):
        read_fluid(bad)
    none = write_artifact(tmp_path / "none.h5", {"fluid": (~solid, "bool")})
    with pytest.raises(ArtifactError, match="none.h5: no 'voxel_size'"):
        voxel_size_of(read_artifact(none))
