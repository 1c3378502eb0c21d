"""Solver checks: iterative vs direct, scaling laws (paper §5.3), failure reporting,
memory guard, periodic tensor, artifact round trip."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flowup.flow import (
    StokesMemoryError,
    cell_centred_velocity,
    count_unknowns,
    estimate_memory_bytes,
    mac,
    permeability_periodic,
    solve_periodic,
    solve_stokes,
)
from flowup.flow import geometries as geo
from flowup.flow.io import read_stokes, write_stokes


@pytest.fixture(scope="module")
def packing():
    solid = geo.overlapping_spheres(20, porosity=0.38, mean_diameter=6.0, seed=7)
    return geo.inflow_domain(solid, 0, 2)


def simple_kappa(result, inset=0.2):
    """Darcy kappa = -mu <u_axis> / <dp/dx> over an inset box (mean velocity over the
    whole box, pressure gradient from the fluid-mean pressures of its two halves)."""
    ax = result.axis
    p = np.moveaxis(result.pressure, ax, 0)
    u = np.moveaxis(result.velocity[ax], ax, 0)
    n = p.shape[0]
    a, b = int(inset * n), int((1 - inset) * n)
    m = (a + b) // 2
    pl, pr = np.nanmean(p[a:m]), np.nanmean(p[m:b])
    dx = (b - a) / 2 * result.voxel_size[ax]
    ubar = 0.5 * (u[a:b] + u[a + 1 : b + 1]).mean()
    return -result.viscosity * ubar / ((pr - pl) / dx)


def test_iterative_matches_superlu(packing):
    r = solve_stokes(packing, 0)
    assert r.converged and r.residual <= 1e-8
    assert r.residual_history.size == r.iterations + 1
    s = mac.assemble(packing, 0)
    x = spla.splu(s.to_csr().tocsc(), permc_spec="COLAMD").solve(s.rhs)
    p, vel = mac.unpack(s, x)
    fl = s.active
    assert np.nanmax(np.abs(r.pressure - p)) <= 1e-6 * np.nanmax(np.abs(p))
    for d in range(3):
        assert np.abs(r.velocity[d] - vel[d]).max() <= 1e-6 * np.abs(vel[0]).max()
    k_it = simple_kappa(r)
    k_lu = simple_kappa(type(r)(**{**r.__dict__, "pressure": p, "velocity": vel}))
    assert k_it == pytest.approx(k_lu, rel=1e-6)
    assert fl.sum() == np.isfinite(r.pressure).sum()


def test_scaling_laws(packing):
    """§5.3: K independent of the inflow magnitude, K = kappa/mu ∝ 1/mu, kappa ∝ c^2."""
    base = solve_stokes(packing, 0)
    k0 = simple_kappa(base)
    fast = solve_stokes(packing, 0, inflow_velocity=-7.5)
    assert simple_kappa(fast) == pytest.approx(k0, rel=1e-8)
    np.testing.assert_allclose(fast.velocity[0], -7.5 * base.velocity[0], rtol=1e-12,
                               atol=1e-14)
    visc = solve_stokes(packing, 0, viscosity=1e-3)
    # conductivity K = kappa / mu: kappa unchanged, so K grows by 1/mu
    assert simple_kappa(visc) / 1e-3 == pytest.approx(k0 / 1.0 * 1e3, rel=1e-8)
    np.testing.assert_allclose(visc.pressure, 1e-3 * base.pressure, rtol=1e-12)
    small = solve_stokes(packing, 0, voxel_size=2.5e-5)
    assert simple_kappa(small) == pytest.approx(k0 * 2.5e-5**2, rel=1e-8)


def test_non_convergence_is_reported(packing):
    lines = []
    r = solve_stokes(packing, 0, maxiter=1, fallback=False, log=lines.append)
    assert not r.converged
    assert np.isfinite(r.residual) and r.residual > 1e-8
    assert r.iterations == 1
    assert any("NOT CONVERGED" in s for s in lines)
    assert r.velocity[0].shape == (packing.shape[0] + 1,) + packing.shape[1:]


def test_fallback_recovers(packing):
    r = solve_stokes(packing, 0, maxiter=2, log=None)
    assert r.converged and len(r.attempts) >= 2


def test_direct_fallback_only(packing):
    # both iterative attempts starved: the SuperLU fallback must deliver
    r = solve_stokes(packing, 0, maxiter=1, fallback_maxiter=1, krylov="gmres", restart=1,
                     precond={"w_iterations": 1})
    assert r.converged and r.method.startswith("superlu")
    assert len(r.attempts) == 3
    # ... and is skipped above direct_max_unknowns
    r = solve_stokes(packing, 0, maxiter=1, fallback_maxiter=1, direct_max_unknowns=100)
    assert not r.converged and len(r.attempts) == 2


def test_memory_guard(packing):
    n = count_unknowns(packing, 0)
    assert n >= mac.assemble(packing, 0).n
    est = estimate_memory_bytes(packing, 0)
    assert est == estimate_memory_bytes(n_unknowns=n, n_cells=packing.size)
    with pytest.raises(StokesMemoryError, match=r"20x20|22x20x20.*MB"):
        solve_stokes(packing, 0, mem_limit_mb=1)
    assert issubclass(StokesMemoryError, MemoryError)
    r = solve_stokes(packing, 0, mem_limit_mb=10_000)
    assert r.converged


def test_log_progress(packing):
    lines = []
    solve_stokes(packing, 0, log=lines.append, log_every=2)
    text = "\n".join(lines)
    assert "assembled" in text and "AMG u_0" in text and "rel. residual" in text


def test_bad_input():
    with pytest.raises(TypeError):
        solve_stokes(np.ones((4, 4, 4)), 0)
    with pytest.raises(ValueError):
        solve_stokes(np.ones((4, 4, 4), bool), 3)
    with pytest.raises(TypeError, match="unknown solver option"):
        solve_stokes(np.ones((4, 4, 4), bool), 0, bogus=1)


def test_periodic_tensor_symmetric():
    solid = geo.overlapping_spheres(14, porosity=0.45, mean_diameter=6.0, seed=11)
    K, results = permeability_periodic(~solid, voxel_size=1e-5, viscosity=2e-3)
    assert all(r.converged for r in results)
    assert np.all(np.diag(K) > 0)
    assert np.abs(K - K.T).max() <= 1e-6 * np.abs(K).max()
    # per-direction solve gives the same column
    r1 = solve_periodic(~solid, 1, voxel_size=1e-5, viscosity=2e-3, body_force=3.0)
    k1 = r1.velocity[1][:, :-1, :].sum() / solid.size / 3.0
    assert k1 == pytest.approx(K[1, 1], rel=1e-6)
    # pressure: periodic part with zero mean
    assert abs(np.nanmean(r1.pressure)) < 1e-8 * np.nanmax(np.abs(r1.pressure))


def test_periodic_closed_pores_left_out_exactly():
    """A closed pore of a periodic medium is at rest under a body force: leaving it out
    (mac.wrapping) changes no velocity, and a cell of closed pores only is an
    error that says so."""
    n = 16
    duct = np.zeros((n, n, n), dtype=bool)
    duct[:, 4:10, 5:11] = True  # a duct along x, closed on itself by the period
    pores = duct.copy()
    pores[3, 13, 2] = pores[9, 1, 13] = True  # single closed cells
    pores[6:9, 12:14, 12:14] = True  # a closed pore of 12 cells
    pores[0, 13, 8] = pores[-1, 13, 8] = True  # a closed pore across the x face
    pores[10, 0:2, 13] = pores[10, -1, 13] = True  # and one across the y face
    ref = solve_periodic(duct, 0, tol=1e-10)
    res = solve_periodic(pores, 0, tol=1e-10)
    assert ref.converged and res.converged
    np.testing.assert_array_equal(res.fluid, duct)
    for d in range(3):
        np.testing.assert_allclose(res.velocity[d], ref.velocity[d], rtol=0, atol=1e-12)
    closed = np.zeros((n, n, n), dtype=bool)
    closed[6:9, 6:9, 6:9] = True
    with pytest.raises(ValueError, match="no fluid path wraps around"):
        solve_periodic(closed, 0)


def test_periodic_packing_with_closed_pores_converges_first_time():
    """A periodic Boolean packing at ~2.5 cells per diameter with ~50 closed pores. With
    the closed pores in the system (single cells: zero rows of the Schur matrix) the
    first attempt broke down and needed the fallback; without them it converges."""
    from flowup.flow.subvoxel import sphere_fluid

    rng = np.random.default_rng(0)
    n = 20
    fluid = sphere_fluid(rng.uniform(0, n, (900, 3)), rng.uniform(1.0, 1.6, 900),
                         (n, n, n), periodic=True)
    assert mac.periodic_labels(fluid)[1] >= 40  # the many closed pores of this test
    res = solve_periodic(fluid, 0, tol=1e-8)
    assert res.converged
    assert len(res.attempts) == 1 and "failed" not in res.attempts[0], res.attempts


def test_periodic_pressure_hierarchy_is_float64():
    """A dense periodic packing (porosity 0.17, 64^3): the Schur matrix is singular but for
    one pinned cell per component, and the coarse candidates keep that near-null space on
    the coarse levels. In float32 their entries round it away and BiCGStab makes no
    progress at all (residual 1.0 after 40 iterations, measured; cutcell and the DEM
    packing cube stagnated the same way); the float64 pressure hierarchy converges in 24."""
    from flowup.flow.precond import BlockPreconditioner
    from flowup.flow.subvoxel import sphere_fluid

    rng = np.random.default_rng(4)
    n = 64
    fluid = sphere_fluid(rng.uniform(0, n, (800, 3)), rng.uniform(3.84, 6.4, 800),
                         (n, n, n), periodic=True)
    res = solve_periodic(fluid, 0, tol=1e-6, fallback=False)
    assert res.converged and res.iterations <= 40, (res.iterations, res.residual)
    pc = BlockPreconditioner.build(mac.assemble(mac.wrapping(fluid), None))
    assert pc.pressure.levels[1].A.dtype == np.float64
    assert pc.velocity[0].levels[1].A.dtype == np.float32  # the others stay float32


def test_cell_centred_and_io_roundtrip(tmp_path, packing):
    r = solve_stokes(packing, 0, voxel_size=1e-5, viscosity=1e-3, inflow_velocity=1e-3)
    cc = cell_centred_velocity(*r.velocity)
    assert cc.shape == packing.shape + (3,)
    np.testing.assert_allclose(cc[..., 0], 0.5 * (r.velocity[0][1:] + r.velocity[0][:-1]))
    with pytest.warns(FutureWarning, match=r"cell_centred_velocity\(\*result.velocity\)"):
        np.testing.assert_array_equal(cell_centred_velocity(r), cc)  # the deprecated call
    path = write_stokes(r, tmp_path / "stokes.h5", extra_attrs={"case": "T"})
    back = read_stokes(path)
    np.testing.assert_array_equal(back.pressure, r.pressure)
    for d in range(3):
        np.testing.assert_array_equal(back.velocity[d], r.velocity[d])
    np.testing.assert_array_equal(back.fluid, r.fluid)
    np.testing.assert_array_equal(back.residual_history, r.residual_history)
    for key in ("converged", "residual", "iterations", "method", "axis", "voxel_size",
                "viscosity", "n_unknowns", "attempts"):
        assert getattr(back, key) == getattr(r, key), key
    from flowup.io import read_artifact

    art = read_artifact(path)
    assert art.units["pressure"] == "Pa" and art.units["velocity/x"] == "m/s"
    assert list(art.group_attrs["velocity"]["shape_x"]) == list(r.velocity[0].shape)


def test_krylov_methods_agree(packing):
    """The two Krylov solvers reach the true-residual tolerance on the same system."""
    from flowup.flow import krylov
    from flowup.flow.precond import BlockPreconditioner

    s = mac.assemble(packing, 0)
    pc = BlockPreconditioner.build(s)
    xs = []
    for fn in (krylov.bicgstab, krylov.gmres):
        r = fn(s.matvec, s.rhs, pc, tol=1e-10)
        assert r.converged and r.residual <= 1e-10
        assert r.true_history[-1][1] == r.residual
        xs.append(r.x)
    for x in xs[1:]:
        assert np.abs(x - xs[0]).max() <= 1e-7 * np.abs(xs[0]).max()


@pytest.mark.parametrize("axis", [0, 2])
def test_defaults_match_legacy_and_superlu(packing, axis):
    """Issue 13: the faster default solver paths (filtered velocity AMG, fused products;
    cycles without pre-smoothing) give the legacy path's and SuperLU's solution and K to
    1e-6, and to within the tolerance of each other."""
    from flowup.flow.solver import LEGACY_OPTIONS, PREVIOUS_OPTIONS

    fluid = packing if axis == 0 else geo.inflow_domain(
        geo.overlapping_spheres(18, porosity=0.33, mean_diameter=5.0, seed=11), axis, 2)
    runs = {name: solve_stokes(fluid, axis, **o) for name, o in
            (("new", {}), ("previous", PREVIOUS_OPTIONS), ("legacy", LEGACY_OPTIONS))}
    new = runs["new"]
    assert all(r.converged and r.residual <= 1e-8 for r in runs.values())
    assert new.attempts[0].startswith("bicgstab") and len(new.attempts) == 1
    s = mac.assemble(fluid, axis)
    p, vel = mac.unpack(s, spla.splu(s.to_csr().tocsc(), permc_spec="COLAMD").solve(s.rhs))
    lu = type(new)(**{**new.__dict__, "pressure": p, "velocity": vel})
    k_lu = simple_kappa(lu)
    for r in runs.values():
        assert simple_kappa(r) == pytest.approx(k_lu, rel=1e-6)
        assert np.nanmax(np.abs(r.pressure - p)) <= 1e-6 * np.nanmax(np.abs(p))
        for d in range(3):
            assert np.abs(r.velocity[d] - vel[d]).max() <= 1e-6 * np.abs(vel[0]).max()
        assert simple_kappa(r) == pytest.approx(simple_kappa(new), rel=1e-7)


def test_cycle_without_presmoothing_is_linear_and_checked(packing):
    """The (0, 2) cycles are fixed linear operators (as GMRES and BiCGStab assume), and a
    bad sweep pair is rejected with the option's name."""
    from flowup.flow.precond import BlockPreconditioner

    s = mac.assemble(packing, 0)
    pc = BlockPreconditioner.build(s)
    assert (pc.velocity[0].presweeps, pc.velocity[0].sweeps) == (0, 2)
    assert (pc.pressure.presweeps, pc.pressure.sweeps) == (0, 2)
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((2, s.n))
    lhs = pc(2.0 * a - 3.0 * b)
    rhs = 2.0 * pc(a) - 3.0 * pc(b)
    assert np.abs(lhs - rhs).max() <= 1e-5 * np.abs(rhs).max()  # float32 hierarchy
    for bad in ((1,), (0, 0), "ab"):
        with pytest.raises(ValueError, match="velocity_sweeps"):
            BlockPreconditioner.build(s, velocity_sweeps=bad)


@pytest.mark.parametrize("axis", [0, None])
def test_fused_matvec_equals_system_matvec(packing, axis):
    from flowup.flow.solver import fused_matvec

    fluid = packing if axis is not None else geo.overlapping_spheres(
        14, porosity=0.6, mean_diameter=5.0, seed=3)
    s = mac.assemble(fluid, axis)
    x = np.random.default_rng(0).standard_normal(s.n)
    ref = s.matvec(x)
    got = fused_matvec(s)(x)
    assert got.shape == ref.shape and got.dtype == np.float64
    assert np.abs(got - ref).max() <= 1e-13 * np.abs(ref).max()
    assert np.abs(s.to_csr() @ x - got).max() <= 1e-13 * np.abs(ref).max()


def test_tentative_prolongator_reproduces_the_wall_candidate(packing):
    """The velocity hierarchies aggregate the candidate D^-1 1 (candidate_steps = 1): the
    tentative prolongator of a velocity block has orthonormal columns and reproduces the
    candidate exactly from its coarse representation."""
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.strength import symmetric_strength_of_connection

    from flowup.flow.amg import tentative_prolongator
    from flowup.flow.precond import PRECOND_DEFAULTS

    assert PRECOND_DEFAULTS["velocity_amg"]["candidate_steps"] == 1
    a = mac.assemble(packing, 0).A[1]
    agg, _ = standard_aggregation(symmetric_strength_of_connection(a, theta=0.0))
    agg = agg.tocsr()
    b = 1.0 / a.diagonal()
    assert b.max() > 1.5 * b.min()  # the walls do show in the candidate
    T, coarse = tentative_prolongator(agg, b)
    rows = np.diff(agg.indptr) > 0
    assert np.allclose((T @ coarse)[rows], b[rows], rtol=1e-12)
    gram = (T.T @ T).toarray()
    assert np.allclose(gram, np.eye(gram.shape[0]), atol=1e-12)


def test_coarse_levels_keep_the_near_null_space():
    """A Neumann graph Laplacian (random conductances on a 12^3 grid) has the constants as
    its null space; each Galerkin coarse operator must keep a null vector, the aggregate
    norms that represent the constants there. With constants again on a coarse level
    (the hierarchy before 2026-12-22) the coarse operators lose it: their smallest
    eigenvalue was 4e-3 of the largest here."""
    from flowup.flow.amg import _sa_setup

    rng = np.random.default_rng(4)
    n = 12
    idx = np.arange(n**3).reshape(n, n, n)
    rows, cols = [], []
    for d in range(3):
        lo = np.take(idx, range(n - 1), axis=d).ravel()
        hi = np.take(idx, range(1, n), axis=d).ravel()
        rows.append(lo)
        cols.append(hi)
    r, c = np.concatenate(rows), np.concatenate(cols)
    w = 10.0 ** rng.uniform(-2, 0, r.size)
    off = sp.coo_matrix((-w, (r, c)), shape=(n**3, n**3))
    off = (off + off.T).tocsr()
    lap = (off - sp.diags(np.asarray(off.sum(axis=1)).ravel())).tocsr()
    mats, info = _sa_setup(lap, max_coarse=20)
    assert info["levels"] >= 3
    for a, _ in mats[1:]:
        ev = np.linalg.eigvalsh(a.toarray())
        assert abs(ev[0]) < 1e-9 * ev[-1]


def test_coarse_filter_keeps_row_sums_and_symmetry():
    """The coarse-operator filter drops the small off-diagonal entries into the diagonal:
    symmetric, same row sums, and no Gershgorin margin shrinks."""
    import scipy.sparse as sp

    from flowup.flow.amg import _filter

    rng = np.random.default_rng(1)
    n = 60
    B = sp.triu(sp.random(n, n, density=0.2, random_state=2, format="csr"), k=1).tocsr()
    B.data = -B.data * rng.choice([1.0, -0.2], B.nnz)  # mostly negative, some positive
    off = (B + B.T).tocsr()
    a = (off + sp.diags(np.abs(off).sum(axis=1).A1 + 0.1)).tocsr()
    a.sort_indices()
    f = _filter(a, 0.1)
    assert f.nnz < a.nnz
    assert abs(f - f.T).max() <= 1e-15
    np.testing.assert_allclose(f.sum(axis=1).A1, a.sum(axis=1).A1, rtol=1e-12, atol=1e-12)

    def margin(m):
        d = m.diagonal()
        return d - (abs(m).sum(axis=1).A1 - np.abs(d))

    assert (margin(f) >= margin(a) - 1e-12).all()
    np.testing.assert_array_equal(f.diagonal() > 0, True)
