"""Cut-cell continuity on exact sphere (and pipe) surfaces, ``flow.boundary: cutcell``.

References as in test_flow_subvoxel.py: Poiseuille flow in a circular pipe off the grid,
simple-cubic arrays against Zick & Homsy (1982, Table 2). Plus the sampled fractions
against the exact sphere volume and cross-section, and the discrete flux balance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_flow_subvoxel import ZICK_HOMSY_SC, pipe_error, random_spheres, sc_error

from flowup.config import ConfigError, load_config, resolve_cases
from flowup.flow import mac, permeability_periodic, solve_periodic, solve_stokes
from flowup.flow.cutcell import FACE_WEIGHTS, CutCells, cut_cells, sampled_fraction
from flowup.flow.geometries import PipeSurface, grid_shifts
from flowup.flow.subvoxel import SphereSurface, sphere_fluid

ROOT = Path(__file__).resolve().parents[1]


def test_sampled_volume_and_aperture_of_a_sphere():
    """Midpoint sampling of one sphere (radius 3.3 cells, off the grid): the sampled solid
    volume and the sampled cross-section of a face plane approach 4/3 pi r^3 and
    pi (r^2 - z^2) as the samples are refined (measured: 1.7 % / 0.4 % off at 2 / 8
    samples per edge for the volume)."""
    c, r = np.array([[6.23, 5.87, 6.41]]), np.array([3.3])
    shape = (13, 12, 13)
    exact = 4 / 3 * np.pi * r[0] ** 3
    errs = []
    for s in (2, 4, 8):
        vol = sampled_fraction(c, r, shape, None, s)
        assert vol.shape == shape and vol.min() >= 0 and vol.max() <= 1
        errs.append(abs((1 - vol).sum() / exact - 1))
    assert errs[2] < errs[0] and errs[2] < 0.01
    # faces of component 0 at x = 6: a disc of radius sqrt(r^2 - 0.23^2)
    ap = sampled_fraction(c, r, (14, 12, 13), 0, 8)
    disc = np.pi * (r[0] ** 2 - 0.23**2)
    assert abs((1 - ap[6]).sum() / disc - 1) < 0.01
    assert np.all(ap[0] == 1) and np.all(ap[13] == 1)  # planes that miss the sphere


def _brute_force_fraction(c, r, shape, d, s, periodic, box_lo, box_hi, spacing):
    """Every sample against every sphere (images of the 27 neighbouring periods)."""
    axes = [(np.arange(shape[j] * (1 if j == d else s)) + (0.0 if j == d else 0.5))
            / (1 if j == d else s) for j in range(3)]
    x = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    solid = np.zeros(x.shape[:3], dtype=bool)
    sp = np.asarray(spacing)
    shifts = ([np.array([i, j, k]) * np.asarray(shape) for i in (-1, 0, 1)
               for j in (-1, 0, 1) for k in (-1, 0, 1)] if periodic else [np.zeros(3)])
    for ci, ri in zip(c, r, strict=True):
        for sh in shifts:
            solid |= (((x - ci - sh) * sp) ** 2).sum(axis=-1) <= ri**2
    if not periodic:
        solid &= np.all((x >= np.asarray(box_lo)) & (x <= np.asarray(box_hi)), axis=-1)
    k = [1 if j == d else s for j in range(3)]
    blocks = solid.reshape(shape[0], k[0], shape[1], k[1], shape[2], k[2])
    return 1.0 - blocks.mean(axis=(1, 3, 5))


@pytest.mark.parametrize("periodic", [False, True])
def test_sampled_fraction_is_the_direct_sample_count(periodic):
    """The column intervals of sampled_fraction count the same samples as testing every
    sample against every sphere: cells and faces of each component, overlapping spheres,
    spheres across the box or the period, anisotropic cells, clipped box."""
    rng = np.random.default_rng(3)
    n = 9
    c = rng.uniform(-1.5, n + 1.5, (25, 3))
    r = rng.uniform(0.4, 3.0, 25)
    box_lo, box_hi = ((0.0, 0.0, 0.0), None) if periodic else ((0.0, 0.3, 1.0),
                                                              (n - 0.5, n - 1.0, n + 0.5))
    spacing = (1.0, 1.1, 0.9)
    for d in (None, 0, 1, 2):
        shape = [n, n - 1, n + 1]
        if d is not None and not periodic:
            shape[d] += 1
        for s in (1, 3):
            got = sampled_fraction(c, r, tuple(shape), d, s, periodic=periodic,
                                   box_lo=box_lo, box_hi=box_hi, spacing=spacing)
            ref = _brute_force_fraction(c, r, shape, d, s, periodic, box_lo,
                                        box_hi or tuple(shape), spacing)
            assert got.dtype == np.float32 and got.shape == tuple(shape)
            assert np.abs(got - ref).max() < 1e-6, (d, s)
            assert 0.05 < got.mean() < 0.95  # the spheres do cut the grid


@pytest.mark.parametrize("samples", [3, 4, 16])
def test_counts_are_the_sampled_fractions_exactly(samples):
    """cut_cells stores solid-sample counts (one byte each up to 6 / 15 samples per edge
    for cells / faces); read as fractions, thresholded and weighted they are the float32
    fractions of sampled_fraction, bit for bit."""
    c, r = random_spheres(25, 12.0, 4)
    surf = SphereSurface(c + [1.0, 0, 0], r, (14, 12, 12), box_lo=(1.0, 0.0, 0.0))
    cut = cut_cells(surf, samples=samples, face_weights="aperture")
    assert cut.samples == samples
    assert cut.volume_data.dtype == (np.uint8 if samples <= 6 else np.uint16)
    assert cut.aperture_data[0].dtype == (np.uint8 if samples <= 15 else np.uint16)
    np.testing.assert_array_equal(
        cut.volume, (1.0 - cut.volume_data / float(samples**3)).astype(np.float32))
    kw = dict(periodic=False, box_lo=surf.box_lo, box_hi=surf.box_hi)
    np.testing.assert_array_equal(
        cut.volume, sampled_fraction(surf.centres, surf.radii, cut.shape, None, samples, **kw))
    as_fractions = CutCells(cut.volume, cut.apertures, cut.phi_min, cut.aperture_min,
                            "aperture", cut.closed)
    assert as_fractions.samples is None and as_fractions.volume.dtype == np.float32
    np.testing.assert_array_equal(cut.fluid, as_fractions.fluid)
    for a, b in zip(cut.open_apertures(), as_fractions.open_apertures(), strict=True):
        assert a.dtype == b.dtype == np.float32
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="counts"):
        CutCells(cut.volume, cut.apertures, samples=samples)


@pytest.mark.parametrize("axis", [0, None])
def test_open_face_masks_assemble_the_float_weight_system(axis):
    """With midpoint weights the solver passes the bool open faces (a quarter of the
    memory of float32 weights); the assembled system is the same, entry for entry."""
    c, r = random_spheres(25, 12.0, 4)
    periodic = axis is None
    shift = [0.0, 0, 0] if periodic else [1.0, 0, 0]
    shape = (12, 12, 12) if periodic else (14, 12, 12)
    surf = SphereSurface(c + shift, r, shape, periodic=periodic,
                         box_lo=(0.0, 0.0, 0.0) if periodic else (1.0, 0.0, 0.0))
    cut = cut_cells(surf)
    masks = cut.flux_weights()
    assert all(m.dtype == bool for m in masks)
    assert all(np.array_equal(m, w == 1) for m, w in zip(masks, cut.open_apertures(),
                                                         strict=True))
    a = mac.assemble(cut.fluid, axis, surface=surf, apertures=masks)
    b = mac.assemble(cut.fluid, axis, surface=surf, apertures=cut.open_apertures())
    for x, y in [*zip(a.A, b.A, strict=True), (a.G, b.G)]:
        assert (x != y).nnz == 0
    np.testing.assert_array_equal(a.rhs, b.rhs)
    assert a.cut_cells and a.aperture is None and b.aperture is None


def test_fractions_periodic_wrap_and_box_clip():
    """A sphere across the periodic boundary has the volume of one inside the grid; an
    inflow surface clips the spheres to the box (the pad before ``box_lo`` is fluid)."""
    r = np.array([2.5])
    inner = cut_cells(SphereSurface(np.array([[6.0, 6.0, 6.0]]), r, (12, 12, 12),
                                    periodic=True))
    wrapped = cut_cells(SphereSurface(np.array([[0.0, 6.0, 11.5]]), r, (12, 12, 12),
                                      periodic=True))
    assert abs(inner.volume.sum() - wrapped.volume.sum()) < 1e-3
    clipped = cut_cells(SphereSurface(np.array([[3.0, 6.0, 6.0]]), r, (12, 12, 12),
                                      box_lo=(3.0, 0.0, 0.0)))
    assert np.all(clipped.volume[:3] == 1) and clipped.volume[3:].min() < 1
    assert np.all(clipped.apertures[0][:3] == 1)


def test_outlet_layer_cell_with_closed_faces_is_left_out():
    """A cut cell of the outlet layer whose six faces (its outlet face included) are all
    closed carries no velocity unknown; it used to count as outlet-connected anyway and
    left an empty pressure column (a singular system). It is no pressure cell now, and
    the solve converges."""
    fluid = np.ones((4, 3, 3), dtype=bool)
    aps = [np.ones(mac.face_shape(fluid.shape, d), dtype=np.float32) for d in range(3)]
    # close both faces of cell (3, 1, 1) along every axis (along x: face 4 is the outlet)
    aps[0][3, 1, 1] = aps[0][4, 1, 1] = 0.0
    aps[1][3, 1, 1] = aps[1][3, 2, 1] = 0.0
    aps[2][3, 1, 1] = aps[2][3, 1, 2] = 0.0
    act = mac.outlet_connected(fluid, 0, aps)
    assert not act[3, 1, 1] and act.sum() == fluid.size - 1
    s = mac.assemble(fluid, 0, apertures=tuple(aps))
    assert s.pressure_cells.size == fluid.size - 1
    assert np.all(np.diff(s.G.tocsc().indptr) > 0)  # every pressure cell has a face
    res = solve_stokes(fluid, 0, cut=CutCells(np.ones(fluid.shape, np.float32),
                                              tuple(aps)))
    assert res.converged and not res.fluid[3, 1, 1]


def test_faces_with_their_centre_in_a_sphere_are_closed():
    """solid_faces="closed" (default): an open face whose centre lies inside a sphere
    carries no velocity unknown; "wall" keeps one there. Both see the same fractions,
    and the closed faces are exactly the face centres strictly inside a sphere."""
    c, r = random_spheres(30, 16.0, 5)
    surf = SphereSurface(c, r, (16, 16, 16), periodic=True)
    closed, wall = cut_cells(surf), cut_cells(surf, solid_faces="wall")
    assert wall.closed is None and np.array_equal(closed.volume, wall.volume)
    centres = np.arange(16) + 0.5
    for d in range(3):
        axes = [centres] * 3
        axes[d] = np.arange(16.0)
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        delta = grid[..., None, :] - c[None, None, None]
        delta -= 16.0 * np.round(delta / 16.0)  # nearest periodic image
        inside = ((delta**2).sum(axis=-1) < r**2).any(axis=-1)
        assert np.array_equal(closed.closed[d], inside)
        assert np.all(closed.open_apertures()[d][inside] == 0)
        assert np.array_equal(closed.open_apertures()[d][~inside],
                              wall.open_apertures()[d][~inside])
    systems = [mac.assemble(cc.fluid, None, surface=surf, apertures=cc.open_apertures())
               for cc in (closed, wall)]
    for d in range(3):
        # every unknown, the decoupled ones taken out exactly (mac.Eliminated) included:
        # the wall scheme's nodes in a sphere have walls all round, so they are decoupled
        fshape = mac.face_shape(surf.shape, d)
        on_shut = [closed.closed[d][np.unravel_index(
            np.concatenate([s.face_dofs[d], s.eliminated.face_dofs[d]]), fshape)]
            for s in systems]
        assert not on_shut[0].any() and on_shut[1].sum() > 0
    with pytest.raises(ValueError, match="solid_faces"):
        cut_cells(surf, solid_faces="open")


def test_open_faces_everywhere_is_the_plain_assembly():
    """Apertures of 1 on every face give exactly the rule-I system (inflow and periodic)."""
    c, r = random_spheres(25, 14.0, 2)
    fluid = sphere_fluid(c, r, (14, 14, 14), periodic=True)
    for axis in (0, None):
        gsh = [mac.face_shape(fluid.shape, d) for d in range(3)]
        if axis is None:
            gsh = [fluid.shape] * 3
        ones = tuple(np.ones(g, dtype=np.float32) for g in gsh)
        fl = fluid if axis is None else mac.outlet_connected(fluid, axis)
        a = mac.assemble(fl, axis, apertures=ones)
        b = mac.assemble(fl, axis)
        assert abs(a.G - b.G).max() == 0 and np.array_equal(a.rhs, b.rhs)
        for x, y in zip(a.A, b.A, strict=True):
            assert abs(x - y).max() == 0


@pytest.mark.parametrize("weights", list(FACE_WEIGHTS))
def test_cutcell_system_is_symmetric_and_weighs_the_divergence(weights):
    c, r = random_spheres(30, 16.0, 5)
    surf = SphereSurface(c, r, (16, 16, 16), periodic=True)
    cut = cut_cells(surf, face_weights=weights)
    system = mac.assemble(cut.fluid, None, surface=surf, apertures=cut.open_apertures())
    K = system.to_csr()
    assert abs(K - K.T).max() < 1e-12
    # every G row is -w, +w (unit face area) with w the flux weight of the row's face:
    # its aperture ("aperture") or 1 ("midpoint")
    g = abs(system.G.tocsr())
    assert system.cut_cells
    if weights == "aperture":
        np.testing.assert_allclose(g.max(axis=1).toarray().ravel(), system.aperture,
                                   rtol=1e-6)
        assert system.aperture.min() >= cut.aperture_min and system.aperture.min() < 0.5
    else:  # all weights 1: the system stores none
        assert system.aperture is None and system.eliminated.aperture is None
        assert np.all(g.max(axis=1).toarray() == 1.0)
    with pytest.raises(ValueError, match="face_weights"):
        cut_cells(surf, face_weights="area")
    # more pressure cells than the rule-I mask: cells whose centre is solid
    assert system.n_p > mac.assemble(sphere_fluid(c, r, (16, 16, 16), periodic=True),
                                     None).n_p


def test_surface_scheme_auto_is_shortley_weller_with_cut_cells_only():
    c, r = random_spheres(20, 12.0, 3)
    surf = SphereSurface(c, r, (12, 12, 12), periodic=True)
    cut = cut_cells(surf)
    aps = cut.open_apertures()
    rule_one = sphere_fluid(c, r, (12, 12, 12), periodic=True)
    for fluid, apertures, same in ((cut.fluid, aps, "shortley-weller"),
                                   (rule_one, None, "gibou")):
        auto = mac.assemble(fluid, None, surface=surf, apertures=apertures)
        other = ({"gibou", "shortley-weller"} - {same}).pop()
        for scheme, equal in ((same, True), (other, False)):
            ref = mac.assemble(fluid, None, surface=surf, apertures=apertures,
                               surface_scheme=scheme)
            diffs = [abs(x - y).max() for x, y in zip(auto.A, ref.A, strict=True)]
            assert (max(diffs) == 0) == equal
    with pytest.raises(ValueError, match="surface_scheme"):
        mac.assemble(rule_one, None, surface=surf, surface_scheme="linear")


def test_inflow_flux_is_conserved_through_every_cross_section():
    """The returned face velocity is the superficial one (aperture x unknown): its sum
    over each face plane normal to the flow is the same flux (discrete continuity)."""
    c, r = random_spheres(20, 18.0, 7)
    shape = (20, 18, 18)
    surf = SphereSurface(c + [2.0, 0, 0], r, shape, box_lo=(2.0, 0.0, 0.0))
    cut = cut_cells(surf)
    res = solve_stokes(cut.fluid, 0, surface=surf, cut=cut, tol=1e-10)
    assert res.converged
    flux = res.velocity[0].sum(axis=(1, 2))
    np.testing.assert_allclose(flux, flux[0], rtol=1e-7)


def _direct(system, rhs):
    import scipy.sparse.linalg as spla

    return spla.splu(system.to_csr().tocsc(), permc_spec="COLAMD").solve(rhs)


def test_decoupled_unknowns_are_eliminated_exactly():
    """Face nodes inside a sphere, kept as unknowns with walls all round
    (``solid_faces="wall"``), couple to no other velocity; solving for them from the
    pressure (the default) gives the same pressure and face velocities as the full
    system, in periodic and inflow mode, with fewer unknowns (direct solves)."""
    c, r = random_spheres(30, 16.0, 5)
    cases = [(SphereSurface(c, r, (16, 16, 16), periodic=True), None)]
    cases.append((SphereSurface(c + [2.0, 0, 0], r, (20, 16, 16), box_lo=(2.0, 0.0, 0.0)),
                  0))
    for surf, axis in cases:
        cut = cut_cells(surf, solid_faces="wall")
        ap = cut.open_apertures()
        full = mac.assemble(cut.fluid, axis, surface=surf, apertures=ap, eliminate=False)
        red = mac.assemble(cut.fluid, axis, surface=surf, apertures=ap)
        assert full.eliminated is None
        n_el = red.eliminated.diagonal.size
        assert n_el > 0.02 * full.n_u and red.n_u == full.n_u - n_el
        if axis is None:  # (the inflow outlet rows are not symmetric in either system)
            assert abs(red.to_csr() - red.to_csr().T).max() < 1e-12
        for direction in ((0, 1, 2) if axis is None else (None,)):
            if axis is None:
                bf, br = mac.periodic_rhs(full, direction), mac.periodic_rhs(red, direction)
            else:
                bf, br = full.rhs, red.rhs
            pf, vf = mac.unpack(full, _direct(full, bf), direction)
            pr, vr = mac.unpack(red, _direct(red, br), direction)
            np.testing.assert_allclose(pr, pf, rtol=1e-9, atol=1e-9 * np.nanmax(abs(pf)))
            for a, b in zip(vr, vf, strict=True):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * abs(vf[0]).max())
        if axis is None:
            with pytest.raises(ValueError, match="direction"):
                mac.unpack(red, np.zeros(red.n))  # which force the eliminated rows feel


def test_dead_ends_are_eliminated_exactly():
    """Flux-free cells (one open face, then the branches they end; many with closed
    faces) leave the system without changing the pressure or a face velocity (direct
    solves against ``eliminate_dead_ends=False``), in periodic and inflow mode, with cut
    cells and on a staircase mask; the removed cells keep their place in ``active`` and
    get their pressure back, their faces carry exactly zero."""
    import scipy.sparse.linalg as spla

    c, r = random_spheres(30, 16.0, 5)
    cases = [(SphereSurface(c, r, (16, 16, 16), periodic=True), None),
             (SphereSurface(c + [2.0, 0, 0], r, (20, 16, 16), box_lo=(2.0, 0.0, 0.0)), 0)]
    rng = np.random.default_rng(0)
    stair = rng.random((14, 12, 12)) > 0.35
    systems = []
    for surf, axis in cases:
        cut = cut_cells(surf)
        for fw in ("midpoint",) if axis is None else ("midpoint", "aperture"):
            ap = CutCells(cut.volume, cut.apertures, face_weights=fw,
                          closed=cut.closed).open_apertures()
            kw = dict(surface=surf, apertures=ap)
            systems.append((cut.fluid, axis, kw))
    systems += [(stair, 0, {}), (mac.wrapping(stair), None, {})]
    layered = False
    for fluid, axis, kw in systems:
        full = mac.assemble(fluid, axis, eliminate_dead_ends=False, **kw)
        red = mac.assemble(fluid, axis, **kw)
        de = red.dead_ends
        assert full.dead_ends is None and de is not None
        def faces(system):  # velocity unknowns, the decoupled eliminated ones included
            el = system.eliminated
            return system.n_u + (0 if el is None else el.diagonal.size)

        assert red.n_p == full.n_p - de.cells.size
        assert faces(red) == faces(full) - de.cells.size
        assert np.array_equal(red.active, full.active)
        assert np.array_equal(red.component_labels(), full.component_labels())
        layered |= int(de.layer.max()) >= 1
        solve_full, solve_red = (spla.splu(x.to_csr().tocsc(), permc_spec="COLAMD").solve
                                 for x in (full, red))
        for direction in ((0, 1, 2) if axis is None else (None,)):
            if axis is None:
                bf, br = mac.periodic_rhs(full, direction), mac.periodic_rhs(red, direction)
            else:
                bf, br = full.rhs, red.rhs
            pf, vf = mac.unpack(full, solve_full(bf), direction)
            pr, vr = mac.unpack(red, solve_red(br), direction)
            assert np.array_equal(np.isnan(pr), np.isnan(pf))
            np.testing.assert_allclose(pr, pf, rtol=1e-9, atol=1e-9 * np.nanmax(abs(pf)))
            for a, b in zip(vr, vf, strict=True):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * abs(vf[0]).max())
            for d in range(3):  # the removed faces carry nothing
                assert not vr[d].reshape(-1)[de.faces[de.block == d]].any()
        if axis is None:
            with pytest.raises(ValueError, match="direction"):
                mac.unpack(red, np.zeros(red.n))
    assert layered  # some branches were peeled in more than one layer


def test_dead_ends_do_not_change_the_iterative_solve():
    """The solver with and without the dead-end elimination gives the same K (inflow
    mode, closed faces, Krylov solves), the eliminated one with fewer unknowns."""
    c, r = random_spheres(30, 16.0, 5)
    surf = SphereSurface(c + [2.0, 0, 0], r, (20, 16, 16), box_lo=(2.0, 0.0, 0.0))
    cut = cut_cells(surf)
    runs = [solve_stokes(cut.fluid, 0, surface=surf, cut=cut, tol=1e-10,
                         eliminate_dead_ends=flag) for flag in (True, False)]
    assert all(x.converged for x in runs)
    assert runs[0].n_unknowns < runs[1].n_unknowns
    np.testing.assert_allclose(runs[0].pressure, runs[1].pressure, rtol=1e-7,
                               atol=1e-7 * np.nanmax(abs(runs[1].pressure)))
    for a, b in zip(runs[0].velocity, runs[1].velocity, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7 * abs(runs[1].velocity[0]).max())


def test_dead_end_cells_peel_a_branch_layer_by_layer():
    """A three-cell side branch off a duct is peeled from its tip (layers 0, 1, 2), the
    inlet layer and the duct stay; without the inlet rule the whole duct would go."""
    fluid = np.zeros((5, 5, 3), dtype=bool)
    fluid[:, 1, 1] = True
    fluid[2, 2:5, 1] = True  # branch along y from the duct cell (2, 1, 1)
    dead, faces = mac.dead_end_cells(fluid, 0)
    assert np.argwhere(dead).tolist() == [[2, 2, 1], [2, 3, 1], [2, 4, 1]]
    # faces of component 1 at y = 2, 3, 4 (below each branch cell), the tip first
    at = np.ravel_multi_index(([2, 2, 2], [2, 3, 4], [1, 1, 1]), (5, 6, 3))
    assert faces[1].index.tolist() == at.tolist()
    assert faces[1].layer.tolist() == [2, 1, 0] and faces[1].high.all()
    assert faces[0].index.size == faces[2].index.size == 0
    s = mac.assemble(fluid, 0)
    assert s.dead_ends.layer.tolist() == [2, 1, 0]  # recovered from the duct outwards
    p, vel = mac.unpack(s, _direct(s, s.rhs))
    assert np.isfinite(p[2, 2:5, 1]).all() and not vel[1][2, 2:5, 1].any()


def test_eliminated_unknowns_do_not_change_the_iterative_solve():
    """The Krylov solve with the eliminated system (pressure block in the operator, exact
    conductances in the preconditioner's Schur matrix) gives the K of the full system."""
    c, r = random_spheres(30, 16.0, 5)
    surf = SphereSurface(c, r, (16, 16, 16), periodic=True)
    cut = cut_cells(surf, solid_faces="wall")  # many decoupled nodes (test above)
    K_red, res = permeability_periodic(cut.fluid, surface=surf, cut=cut, tol=1e-9)
    K_full, full = permeability_periodic(cut.fluid, surface=surf, cut=cut, tol=1e-9,
                                         eliminate=False)
    assert all(x.converged for x in res + full)
    np.testing.assert_allclose(K_red, K_full, rtol=1e-6, atol=1e-9 * K_full.max())
    assert res[0].n_unknowns < full[0].n_unknowns


def test_cut_fluid_mask_is_required():
    surf = SphereSurface(np.array([[6.0, 6.0, 6.0]]), [2.5], (12, 12, 12), periodic=True)
    cut = cut_cells(surf)
    with pytest.raises(ValueError, match="cut.fluid"):
        solve_periodic(sphere_fluid(surf.centres, surf.radii, (12, 12, 12), periodic=True),
                       0, surface=surf, cut=cut)
    with pytest.raises(ValueError, match="samples"):
        cut_cells(surf, samples=0)
    assert isinstance(cut, CutCells) and cut.fluid.sum() > 0


def cut_pipe_error(radius: float, offset=(0.17, -0.11)) -> float:
    n = int(np.ceil(2 * radius)) + 2
    ps = PipeSurface((2, n, n), radius, n / 2 + offset[0], n / 2 + offset[1])
    cut = ps.cut_cells()
    r = solve_periodic(cut.fluid, 0, surface=ps, cut=cut)
    assert r.converged
    return r.velocity[0][:1].sum() / (np.pi * radius**4 / 8) - 1


def test_pipe_poiseuille_cutcell_second_order():
    """The pipe axis at 4 sub-voxel offsets per radius (the error at one offset wobbles
    with where the wall falls between the nodes): the RMS error falls at order ~2
    (measured over 8 offsets: RMS 0.37 / 0.23 / 0.14 / 0.033 / 0.025 % at R = 3.3 ..
    13.2 cells, fitted order 2.1, docs/flow.md); subvoxel: +3.2 % at R = 3.3."""
    radii = np.array([3.3, 4.7, 6.6, 9.4, 13.2])
    offsets = grid_shifts(4)[:, 1:]
    rms = np.array([np.sqrt(np.mean([cut_pipe_error(R, o) ** 2 for o in offsets]))
                    for R in radii])
    order = -np.polyfit(np.log(radii), np.log(rms), 1)[0]
    assert order > 1.5
    assert rms[-1] < 5e-4
    assert rms[0] < 0.25 * abs(pipe_error(radii[0], True))


def sc_error_cut(n: int, c: float, shift=(0.0, 0.0, 0.0)) -> float:
    a = (3 * c / (4 * np.pi)) ** (1 / 3) * n
    centre = np.array([[n / 2, n / 2, n / 2]]) + np.asarray(shift)
    surf = SphereSurface(centre, [a], (n, n, n), periodic=True)
    cut = cut_cells(surf)
    r = solve_periodic(cut.fluid, 0, surface=surf, cut=cut)
    assert r.converged
    return r.velocity[0][:n].sum() / n**3 / (n**3 / (6 * np.pi * a * ZICK_HOMSY_SC[c])) - 1


@pytest.mark.parametrize("n", [12, 16])
def test_simple_cubic_array_cutcell_vs_zick_homsy(n):
    """Sphere on a grid node. Measured (docs/flow.md): cutcell at 12 cells within 1.9 %
    for every c (the largest at c = 0.027), at 16 cells within 0.8 %; subvoxel up to
    4.8 % / 3.6 %. The former cut-cell scheme (Gibou walls, aperture-weighted fluxes)
    reached 4.1 % at 12 cells."""
    cs = list(ZICK_HOMSY_SC)
    cc = np.array([sc_error_cut(n, c) for c in cs])
    assert np.abs(cc).max() < (0.025 if n == 12 else 0.012)
    assert np.abs(cc).max() < 0.5 * np.abs([sc_error(n, c, "subvoxel") for c in cs]).max()


def test_config_cutcell_needs_eq19():
    cfg = load_config(ROOT / "config" / "cases.yaml")
    cfg.setdefault("defaults", {}).setdefault("flow", {})["boundary"] = "cutcell"
    with pytest.raises(ConfigError, match=r"case 'A', key 'comparison.snapshots'"):
        resolve_cases(cfg)  # the conventions comparison needs the hybge-flow3d formula
    cfg["cases"]["A"].pop("comparison")
    assert resolve_cases(cfg)["A"]["flow"]["boundary"] == "cutcell"
    cfg["profile"] = "paper"  # hybge-flow3d conventions: its formula
    with pytest.raises(ConfigError, match=r"case 'A', key 'flow.boundary'.*eq19"):
        resolve_cases(cfg)


def bcc_kappa_cut(n: int, c: float) -> float:
    """kappa / L^2 of the body-centred cubic array of test_flow_subvoxel, cutcell."""
    a = (3 * c / (8 * np.pi)) ** (1 / 3) * n
    centres = np.array([[0.0, 0.0, 0.0], [n / 2, n / 2, n / 2]]) + 0.25
    surf = SphereSurface(centres, [a, a], (n, n, n), periodic=True)
    cut = cut_cells(surf)
    r = solve_periodic(cut.fluid, 0, surface=surf, cut=cut)
    assert r.converged
    return r.velocity[0][:n].sum() / n**3 / n**2


@pytest.mark.slow
@pytest.mark.parametrize("c", [0.1, 0.5])
def test_bcc_array_cutcell_self_convergence(c):
    """cutcell at 12, 16 and 24 cells against cutcell at 48 (measured +0.65 / +0.07 /
    -0.03 % at c = 0.1, +0.18 / -0.17 / -0.33 % at c = 0.5: within the 48-cell value's
    own error), and at 48 cells within 0.5 % of subvoxel (measured 0.00 %, +0.31 %)."""
    from test_flow_subvoxel import bcc_kappa

    ref = bcc_kappa_cut(48, c)
    assert abs(ref / bcc_kappa(48, c, "subvoxel") - 1) < 0.005
    for n in (12, 16, 24):
        assert abs(bcc_kappa_cut(n, c) / ref - 1) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("n", [12, 16])
def test_simple_cubic_cutcell_any_placement(n):
    """The sphere moved off the grid node by sub-voxel shifts (the reference K does not
    depend on where it sits): cutcell is within 3 % of Zick & Homsy for every c >= 0.1
    and each of 8 shifts at 12 and 16 cells per period (measured at most 1.53 % / 0.81 %
    with the closed faces, docs/flow.md); here the three densest arrays, where subvoxel
    reaches 5.4 / 7.1 % at 12 cells and staircase 38 %, and 4 shifts, to keep the test
    short."""
    worst = max(abs(sc_error_cut(n, c, shift)) for c in (0.216, 0.343, 0.45)
                for shift in grid_shifts(4))
    assert worst < (0.02 if n == 12 else 0.01)


def _local_schur_diagonal(system) -> np.ndarray:
    """diag(G^T diag(A)^-1 G) over the pressure unknowns from the assembled matrices,
    with the eliminated faces' own rows (mac.Eliminated): the reference for the
    preconditioner's local mass term."""
    dinv = np.concatenate([1.0 / a.diagonal() for a in system.A])
    g2 = system.G.multiply(system.G).tocsr()
    diag = g2.T @ dinv
    if system.eliminated is not None:
        ge = system.eliminated.gradient
        diag = diag + ge.multiply(ge).T @ (1.0 / system.eliminated.diagonal)
    return np.asarray(diag).ravel()


@pytest.mark.parametrize("periodic", [False, True])
def test_local_mass_term_is_the_local_schur_diagonal(periodic):
    """With cut cells the preconditioner's short-wave term is c / m_i, m_i the diagonal of
    G^T diag(A)^-1 G (the eliminated faces included; periodic mode: without the pinned
    cells), c = 0.25; without cut cells ("auto") it stays the uniform 0.5 I. Both give
    the same solution."""
    from flowup.flow.precond import MASS_COEF, BlockPreconditioner

    c, r = random_spheres(30, 16.0, 5)
    if periodic:
        surf = SphereSurface(c, r, (16, 16, 16), periodic=True)
    else:
        surf = SphereSurface(c + [2.0, 0, 0], r, (20, 16, 16), box_lo=(2.0, 0.0, 0.0))
    cut = cut_cells(surf)
    axis = None if periodic else 0
    system = mac.assemble(cut.fluid, axis, surface=surf, apertures=cut.open_apertures())
    assert system.eliminated is not None  # the eliminated faces' share is checked too
    assert system.pinned_cells.size == (1 if periodic else 0)
    pc = BlockPreconditioner.build(system)
    assert pc.mass_term.shape == (system.n_p,)
    np.testing.assert_allclose(pc.mass_term,
                               MASS_COEF["local"] / _local_schur_diagonal(system), rtol=1e-12)
    assert BlockPreconditioner.build(system, mass="identity").mass_term is None
    staircase = mac.assemble(sphere_fluid(surf.centres, surf.radii, surf.shape, periodic),
                             axis)
    assert BlockPreconditioner.build(staircase).mass_term is None  # auto: uniform
    with pytest.raises(ValueError, match="unknown mass option 'lumped'"):
        BlockPreconditioner.build(system, mass="lumped")
    solve = solve_periodic if periodic else solve_stokes
    runs = [solve(cut.fluid, 0, surface=surf, cut=cut, tol=1e-10, mass=m)
            for m in ("auto", "identity")]
    assert all(x.converged and x.attempts[0].startswith("bicgstab") for x in runs)
    for a, b in zip(runs[0].velocity, runs[1].velocity, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7 * abs(runs[1].velocity[0]).max())


@pytest.mark.parametrize("spacing", [(1.0, 1.0, 1.0), (1.0, 1.0, 2.0), (1.0, 0.5, 1.0)])
def test_schur_approximation_is_gt_w_g_with_face_areas(spacing):
    """The preconditioner's face-by-face Schur matrix is G^T diag(W) G (+ the eliminated
    faces' G_e^T D_e^-1 G_e) with the assembled G, whose entries carry the aperture
    weights and, on anisotropic cells, the face areas 1 / r_d: it used to leave the areas
    out (cutcell on cells of aspect 2: 41 -> 27 iterations; 198 -> 101 at aspect 1/2)."""
    import scipy.sparse as sps

    from flowup.flow.precond import _flux_weighted, local_schur_diagonal, schur_matrix

    sp_ = np.asarray(spacing)
    shape = tuple(int(round(16 / s)) for s in spacing)
    c, r = random_spheres(30, 16.0, 5)
    surf = SphereSurface(c / sp_, r, shape, periodic=True, spacing=spacing)
    cut = cut_cells(surf, face_weights="aperture")
    rs = tuple(float(s) for s in sp_ / np.prod(sp_) ** (1 / 3))
    system = mac.assemble(cut.fluid, None, surface=surf, apertures=cut.open_apertures(),
                          spacing=rs)
    assert system.eliminated is not None and system.aperture is not None
    dinv = np.concatenate([1.0 / a.diagonal() for a in system.A])
    S = schur_matrix(system, _flux_weighted(system, dinv.copy()))
    G, el = system.G.tocsr(), system.eliminated
    ref = (G.T @ sps.diags(dinv) @ G
           + el.gradient.T @ sps.diags(1.0 / el.diagonal) @ el.gradient)
    keep = system.full_to_reduced >= 0  # S spans the pinned cells too
    np.testing.assert_allclose(S.toarray()[np.ix_(keep, keep)], ref.toarray(), rtol=1e-12,
                               atol=1e-14)
    np.testing.assert_allclose(
        local_schur_diagonal(system, _flux_weighted(system, dinv.copy()))[keep],
        _local_schur_diagonal(system), rtol=1e-12)
