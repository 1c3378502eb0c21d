"""Discretisation checks of the MAC Stokes system (flowup.flow.mac).

"K" in these tests is the permeability kappa = mu <u> / |grad p| [m^2] computed by small
helpers here (the upscaling stage proper lives in flowup.upscale).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from flowup.flow import geometries as geo
from flowup.flow import mac, solve_periodic, solve_stokes

DUCT = 0.0351443  # kappa / a^2 of a square duct of side a (fully developed Poiseuille)


def direct(system, rhs=None):
    b = system.rhs if rhs is None else rhs
    x = spla.splu(system.to_csr().tocsc(), permc_spec="COLAMD").solve(b)
    return x, np.linalg.norm(b - system.matvec(x)) / np.linalg.norm(b)


def periodic_kappa(fluid, wall_treatment="corner_zero", direction=0):
    """Superficial mean velocity per unit body force (mu = h = 1), direct solve."""
    s = mac.assemble(fluid, None, wall_treatment)
    x, res = direct(s, mac.periodic_rhs(s, direction))
    assert res < 1e-10
    _, vel = mac.unpack(s, x)
    u = np.take(vel[direction], np.arange(fluid.shape[direction]), axis=direction)
    return u.sum() / fluid.size


def developed_kappa(result, lo=1 / 3, hi=2 / 3):
    """kappa = mu Q / (A |dp/dx|) between two cross-sections of a duct along result.axis."""
    ax = result.axis
    p = np.moveaxis(result.pressure, ax, 0)
    u = np.moveaxis(result.velocity[ax], ax, 0)
    n = p.shape[0]
    i1, i2 = int(lo * n), int(hi * n)
    h = result.voxel_size
    lat = [h[d] for d in range(3) if d != ax]
    dpdx = (np.nanmean(p[i2]) - np.nanmean(p[i1])) / ((i2 - i1) * h[ax])
    q = u[n // 2].sum() * lat[0] * lat[1]
    area = p[0].size * lat[0] * lat[1]
    return result.viscosity * q / (area * abs(dpdx))


def test_system_is_symmetric_and_divergence_free():
    solid = geo.overlapping_spheres(12, seed=3)
    fluid = geo.inflow_domain(solid, 1, 2)
    s = mac.assemble(fluid, 1)
    K = s.to_csr()
    assert abs(K - K.T).max() < 1e-14
    x, res = direct(s)
    assert res < 1e-10
    p, vel = mac.unpack(s, x)
    div = sum(np.diff(vel[d], axis=d) for d in range(3))
    assert np.abs(div[s.active]).max() < 1e-10
    # inflow flux equals outflow flux
    q_in = vel[1][:, 0, :].sum()
    q_out = vel[1][:, -1, :].sum()
    assert q_in > 0 and abs(q_in - q_out) < 1e-10 * q_in
    assert np.isnan(p[~s.active]).all() and np.isfinite(p[s.active]).all()


def test_slit_exact_discrete_profile():
    """Plane slit of n cells: with walls half a cell beyond the outermost faces (the
    reflection ghost) the discrete solution is the exact parabola shifted by h^2/8 f/mu,
    so K_h = n^2/12 (1 + 2/n^2) exactly; it is not exactly n^2/12 (K_h -> n^2/12 at
    second order)."""
    for n in (1, 2, 5, 16):
        fluid = geo.slit_periodic(n)
        k = periodic_kappa(fluid) * fluid.size / fluid.sum()  # mean over the slit
        assert k == pytest.approx(n**2 / 12 * (1 + 2 / n**2), rel=1e-10)


def test_slit_via_public_api_scaling():
    h, mu, f, n = 1e-4, 1e-3, 250.0, 8
    fluid = geo.slit_periodic(n)
    r = solve_periodic(fluid, 0, voxel_size=h, viscosity=mu, body_force=f)
    assert r.converged and r.residual <= 1e-8
    u = r.velocity[0][:-1]
    mean = u[fluid].mean()
    H = n * h
    assert mean == pytest.approx(f * H**2 / (12 * mu) * (1 + 2 / n**2), rel=1e-7)
    assert r.velocity[0].shape == (3, 2, n + 1)
    np.testing.assert_array_equal(r.velocity[0][-1], r.velocity[0][0])


def test_square_duct_second_order():
    """Square duct of n x n cells: kappa_h / (0.0351443 n^2) - 1 = 1.50 % at n = 16 and
    0.67 % at n = 24 (reflection at the walls), observed order 2."""
    errs = {}
    for n in (8, 16, 24, 32):
        k = periodic_kappa(geo.square_duct_periodic(n)) * (n + 1) ** 2 / n**2
        errs[n] = k / (DUCT * n**2) - 1
    assert errs[16] == pytest.approx(0.01496, abs=1e-4)
    assert errs[24] == pytest.approx(0.00668, abs=1e-4)
    assert all(e > 0 for e in errs.values())
    order_16_32 = np.log(errs[16] / errs[32]) / np.log(2)
    order_16_24 = np.log(errs[16] / errs[24]) / np.log(1.5)
    assert order_16_32 == pytest.approx(2.0, abs=0.05)
    assert order_16_24 == pytest.approx(2.0, abs=0.05)


def test_duct_treatments_agree_without_corners():
    """A grid-aligned duct has only plane walls: reflect and corner_zero coincide."""
    fl = geo.square_duct_periodic(10)
    assert periodic_kappa(fl, "reflect") == pytest.approx(periodic_kappa(fl, "corner_zero"),
                                                          rel=1e-12)
    assert periodic_kappa(fl, "zero") > 1.1 * periodic_kappa(fl, "reflect")


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_inflow_duct_matches_periodic(axis):
    """Inflow-driven duct (lateral no-slip, parabolic inflow, traction-free outlet): the
    fully developed section reproduces the periodic duct permeability."""
    n, length = 8, 48
    shape = [n, n, n]
    shape[axis] = length
    r = solve_stokes(np.ones(shape, bool), axis, voxel_size=2.0, viscosity=0.5)
    assert r.converged
    k = developed_kappa(r) / 4.0  # voxel units
    k_per = periodic_kappa(geo.square_duct_periodic(n)) * (n + 1) ** 2 / n**2
    assert k == pytest.approx(k_per, rel=2e-4)
    # outlet pressure ~ 0 (traction free), inlet higher
    p = np.moveaxis(r.pressure, axis, 0)
    assert p[0].mean() > 10 * abs(p[-1].mean())


def test_inflow_profile_and_convention():
    fluid = np.ones((6, 5, 4), bool)
    r = solve_stokes(fluid, 0, inflow_velocity=3.0)
    ux = r.velocity[0]
    assert ux.shape == (7, 5, 4) and r.velocity[1].shape == (6, 6, 4)
    assert r.velocity[2].shape == (6, 5, 5)
    prof = mac.inflow_profile((6, 5, 4), 0) * 3.0
    np.testing.assert_allclose(ux[0], prof)
    # lateral boundary faces are walls
    assert np.all(r.velocity[1][:, [0, -1], :] == 0)
    assert np.all(r.velocity[2][:, :, [0, -1]] == 0)
    # same flux through every cross-section (mass conservation)
    q = ux.sum(axis=(1, 2))
    np.testing.assert_allclose(q, q[0], rtol=1e-7)


def test_dead_end_pocket_and_isolated_cells():
    """A side pocket connected to the channel only carries (almost) no flow and does not
    make the system singular; cells not connected to the outlet are left out."""
    fluid = np.zeros((20, 9, 6), bool)
    fluid[:, 2:5, 1:5] = True  # channel along x
    fluid[8:11, 5:8, 1:5] = True  # dead-end pocket off the channel side
    fluid[15:17, 7:9, 1:3] = True  # isolated blob (touches nothing)
    r = solve_stokes(fluid, 0)
    assert r.converged
    assert not r.fluid[15:17, 7:9, 1:3].any()
    assert np.isnan(r.pressure[15:17, 7:9, 1:3]).all()
    assert r.fluid[8:11, 5:8, 1:5].all()
    uy = r.velocity[1]
    q = r.velocity[0][10].sum()
    pocket_flux = np.abs(uy[8:11, 6:8, 1:5]).sum()
    assert pocket_flux < 0.05 * q


def test_no_path_raises():
    fluid = np.ones((10, 4, 4), bool)
    fluid[5] = False
    with pytest.raises(ValueError, match="no fluid path"):
        solve_stokes(fluid, 0)


def test_periodic_labels_wrap():
    m = np.zeros((6, 4, 4), bool)
    m[0, 1, 1] = m[5, 1, 1] = True  # connected through the periodic x boundary
    m[2, 2, 2] = True
    lab, n = mac.periodic_labels(m)
    assert n == 2 and lab[0, 1, 1] == lab[5, 1, 1] != lab[2, 2, 2]


def test_wrapping_components_through_open_faces():
    """mac.wrapping keeps a component only if it wraps around the periodic cell: a ring
    closed by the period wraps; one closed face on the ring (cut-cell aperture 0) or a
    pore that only straddles a face of the cell does not."""
    n = 6
    fluid = np.zeros((n, n, n), dtype=bool)
    fluid[:, 1, 1] = True  # a ring along x, closed on itself by the period
    fluid[0, 4, 4] = fluid[-1, 4, 4] = True  # a two-cell pore across the x face
    ring = np.zeros_like(fluid)
    ring[:, 1, 1] = True
    np.testing.assert_array_equal(mac.wrapping(fluid), ring)
    open_faces = [np.ones((n, n, n), dtype=np.float32) for _ in range(3)]
    assert int(mac.wrapping(fluid, open_faces).sum()) == n
    cut = [a.copy() for a in open_faces]
    cut[0][3, 1, 1] = 0.0  # the face between cells 2 and 3 of the ring is closed
    assert not mac.wrapping(fluid, cut).any()
    seam = [a.copy() for a in open_faces]
    seam[0][0, 1, 1] = 0.0  # the ring's crossing of the x face is closed
    assert not mac.wrapping(fluid, seam).any()


@pytest.mark.parametrize("layout", ["inflow", "periodic"])
def test_aperture_labels_are_the_components_through_open_faces(layout):
    """With every face open the components are scipy.ndimage.label's (same numbering up to
    a permutation); closing the faces of one plane splits them there, and only there."""
    import scipy.ndimage as ndi

    rng = np.random.default_rng(3)
    mask = rng.random((9, 8, 7)) > 0.4
    extra = 1 if layout == "inflow" else 0
    shapes = [tuple(n + (extra if j == d else 0) for j, n in enumerate(mask.shape))
              for d in range(3)]
    opened = [np.ones(s, dtype=np.float32) for s in shapes]
    lab, n = mac.aperture_labels(mask, opened)
    ref, nref = ndi.label(mask)
    assert n == nref and np.array_equal(lab > 0, mask)
    pairs = set(zip(lab[mask].tolist(), ref[mask].tolist(), strict=True))
    assert len(pairs) == n  # a one-to-one map of the labels
    cut = [a.copy() for a in opened]
    cut[0][4] = 0.0  # the x faces between cells x = 3 and x = 4
    lab2, n2 = mac.aperture_labels(mask, cut)
    left, right = ndi.label(mask[:4]), ndi.label(mask[4:])
    assert n2 == left[1] + right[1]
    assert not set(lab2[:4][mask[:4]].tolist()) & set(lab2[4:][mask[4:]].tolist())
