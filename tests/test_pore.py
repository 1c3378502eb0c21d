"""Pore stage: rule-I voxelization, trim, pad, connectivity, porosity steps, artifacts."""

import numpy as np
import pytest

from flowup.dem.snapshot import Snapshot, read_snapshot, write_snapshot
from flowup.io import ArtifactError, provenance, read_artifact, write_artifact
from flowup.pore import (
    POROSITY_STEPS,
    PoreGeometryError,
    VoxelGrid,
    connect_sample,
    layer_cells,
    pad_inlet,
    pore_geometry,
    trim,
    voxel_grid,
    voxelize,
    voxelize_reference,
)
from flowup.pore.io import read_fluid, read_solid, write_fluid, write_solid


def _brute(positions, radii, grid):
    """Every cell centre against every sphere (tiny grids only)."""
    axes = [grid.cell_centres(a) for a in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    pts = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    d2 = ((pts[:, None, :] - positions[None, :, :]) ** 2).sum(-1)
    return (d2 <= radii[None, :] ** 2).any(axis=1).reshape(grid.shape)


def _packing(rng, n, box):
    radii = 0.04 * box.max() * (1 + rng.random(n))
    pos = rng.random((n, 3)) * box
    return pos, radii


# ------------------------------------------------------------------ voxel grid, rule I


def test_grid_cube_is_papers_grid():
    g = voxel_grid([0, 0, 0], [2.0, 2.0, 2.0], 16)
    assert g.shape == (16, 16, 16) and g.voxel_size == pytest.approx((0.125,) * 3)
    assert g.origin == pytest.approx((0, 0, 0))


def test_grid_compressed_box_isotropic_and_centred():
    # oedometric: lateral edges kept, height 0.934 -> longest edge gets N, z round(0.934 N)
    g = voxel_grid([1.0, 1.0, 1.0], [2.0, 2.0, 1.934], 50)
    assert g.voxel_size == pytest.approx((0.02,) * 3)
    h = g.voxel_size[2]
    assert g.shape == (50, 50, 47)  # 46.7 cells
    assert g.origin[2] + g.shape[2] * h / 2 == pytest.approx(1.467)
    assert abs(g.origin[2] - 1.0) <= h / 2


@pytest.mark.parametrize(("top", "nz"), [(1.934, 47), (1.946, 47), (1.954, 48)])
def test_grid_walls_anchor_puts_both_walls_on_cell_faces(top, nz):
    g = voxel_grid([1.0, 1.0, 1.0], [2.0, 2.0, top], 50, anchor="walls")
    h = g.voxel_size[0]
    assert h == pytest.approx(0.02) and g.shape == (50, 50, nz)
    zc = g.cell_centres(2)
    # first and last cells touch the walls exactly; the extent is the box
    assert zc[0] - h / 2 == pytest.approx(1.0) and zc[-1] + h / 2 == pytest.approx(top)
    assert g.extent == pytest.approx([1.0, 1.0, top - 1.0])
    # the lateral axes are whole numbers of cells: uniform, no seam
    assert g.seam[:2] == (50, 50) and g.slip[:2] == (0.0, 0.0)
    np.testing.assert_allclose(g.cell_centres(0), 1.0 + (np.arange(50) + 0.5) * h)
    # the misfit sits at mid-height: spacing h everywhere except one gap h + slip there
    gaps = np.diff(zc)
    assert g.seam[2] == nz // 2 and abs(g.slip[2]) <= h / 2 + 1e-12
    assert g.slip[2] == pytest.approx(top - 1.0 - nz * h)
    np.testing.assert_allclose(np.delete(gaps, nz // 2 - 1), h)
    assert gaps[nz // 2 - 1] == pytest.approx(h + g.slip[2])


def test_grid_walls_anchor_edge_of_whole_cells_is_uniform():
    g = voxel_grid([1.0, 1.0, 1.0], [2.0, 2.0, 1.94], 50, anchor="walls")  # 47 cells of 0.02
    assert g.shape == (50, 50, 47) and g.seam == (50, 50, 47) and g.slip == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(np.diff(g.cell_centres(2)), 0.02)


def test_grid_rejects_unknown_anchor():
    with pytest.raises(ValueError, match="anchor"):
        voxel_grid([0, 0, 0], [1, 1, 1], 16, anchor="bottom")


def test_grid_rejects_bad_box():
    with pytest.raises(ValueError, match="positive"):
        voxel_grid([0, 0, 0], [1, 0, 1], 16)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rule_I_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    box = np.array([1.0, 1.0, 0.9])
    pos, radii = _packing(rng, 40, box)
    pos[0] = [-0.02, 0.5, 0.5]  # sphere sticking out of the box: clipped
    grid = voxel_grid(np.zeros(3), box, 24)
    solid = voxelize(pos, radii, grid)
    np.testing.assert_array_equal(solid, _brute(pos, radii, grid))
    np.testing.assert_array_equal(solid, voxelize_reference(pos, radii, grid))


@pytest.mark.parametrize("seed", [0, 1])
def test_rule_I_on_a_grid_with_seams_matches_brute_force(seed):
    # two short edges (y, z) -> seams on both; spheres straddle the seams and the walls
    rng = np.random.default_rng(seed)
    box = np.array([1.0, 0.93, 0.87])
    pos, radii = _packing(rng, 40, box)
    pos[:4, 2] = 0.87 / 2 + rng.uniform(-0.03, 0.03, 4)  # across the z seam
    grid = voxel_grid(np.zeros(3), box, 24, anchor="walls")
    assert grid.seam[0] == 24 and grid.seam[1] < 22 and grid.seam[2] < 21
    assert grid.slip[1] != 0 and grid.slip[2] != 0
    solid = voxelize(pos, radii, grid)
    np.testing.assert_array_equal(solid, _brute(pos, radii, grid))
    np.testing.assert_array_equal(solid, voxelize_reference(pos, radii, grid))


def test_rule_I_centre_on_surface_is_solid_and_inputs_untouched():
    grid = VoxelGrid((4, 4, 4), 1.0, (0.0, 0.0, 0.0))
    pos = np.array([[1.5, 1.5, 1.5]])
    radii = np.array([1.0])  # the 6 face neighbours' centres lie exactly on the surface
    keep = pos.copy()
    solid = voxelize(pos, radii, grid)
    assert solid.sum() == 7 and solid[1, 1, 1] and solid[2, 1, 1] and not solid[2, 2, 1]
    np.testing.assert_array_equal(pos, keep)


def test_rule_I_volume_converges_to_sphere():
    grid = voxel_grid([0, 0, 0], [1, 1, 1], 96)
    solid = voxelize([[0.5, 0.5, 0.5]], [0.3], grid)
    vol = solid.sum() * np.prod(grid.voxel_size)
    # r = 28.8 voxels: ~4 pi r^2 = 1e4 cut surface voxels whose errors largely cancel
    # (lattice-point count, ~1e-3 relative); measured -0.037 %
    assert vol == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=2e-3)


def test_rule_I_empty_and_far_spheres():
    grid = voxel_grid([0, 0, 0], [1, 1, 1], 16)
    assert not voxelize(np.zeros((0, 3)), np.zeros(0), grid).any()
    assert not voxelize([[5.0, 5.0, 5.0]], [0.5], grid).any()
    with pytest.raises(ValueError):
        voxelize([[0.5, 0.5, 0.5]], [0.1, 0.2], grid)


# ------------------------------------------------------------------ trim, pad, connectivity


def _graded_trimmed_porosity(top, grid_n, trim_fraction, profile, **grid_kw):
    """Trimmed porosity of a layered medium in the box [0, 1]^2 x [0, top] on the rule-I grid.

    Every z layer of the trimmed cross-section is fluid in ``round(profile(s) m)`` of its
    ``m`` cells (``s``: distance of the layer's cell centres from the nearer z wall), so the
    grid samples the porosity profile exactly at its cell centres, up to ``1/(2m)``.
    """
    grid = voxel_grid([0, 0, 0], [1.0, 1.0, top], grid_n, **grid_kw)
    z = grid.cell_centres(2)
    t = layer_cells(trim_fraction, grid_n)
    side = grid.shape[0] - 2 * t
    m = side * side
    n_fluid = np.floor(profile(np.minimum(z, top - z)) * m + 0.5)
    solid = np.ones(grid.shape, dtype=bool)
    rank = np.arange(m).reshape(side, side, 1)
    solid[t:-t, t:-t, :] = rank >= n_fluid[None, None, :]
    dom = pore_geometry(solid, "z", trim_fraction, 0.0, grid_n=grid_n, connectivity=False)
    return dom.porosity["trimmed"], dom.sample_shape[2], m


@pytest.mark.parametrize("anchor", ["walls", "centre"])
def test_trimmed_porosity_follows_a_moving_wall_smoothly(anchor):
    # A void-rich wall layer like a packing's: phi(s) = phi_b + (1 - phi_b) exp(-s / lam)
    # at distance s from the nearer z wall. The top wall moves down by h/8 steps over 3
    # cells (round(L_z/h) changes three times). The exact porosity of the physical trim box
    # [d, top - d] (eq. 9, d = p1 N h from the actual walls) is smooth in the wall position:
    # phi = phi_b + 2 (1 - phi_b) lam (exp(-d/lam) - exp(-top/(2 lam))) / H, H = top - 2d.
    # With both walls on cell faces the sample is the physical trim box sampled at cell
    # centres except for its bulk height (rounded by <= h/2 at the seam), so its error is
    # at most: midpoint rule on the two wall layers, 2 (h^2/24) |phi'(d)| / H; height
    # rounding, |phi_b - phi| / (2 n); cell-count rounding per layer, 1 / (2 m).
    # The centred grid (default) instead moves the sample faces by h/4 against the walls, so it
    # gains or loses half a cell of the steep wall layer at both walls whenever
    # round(L_z/h) changes: several times that bound.
    n_side, p1 = 50, 0.02
    h = 1.0 / n_side
    phi_b, lam = 0.4, 1.5 * h
    d = layer_cells(p1, n_side) * h

    def profile(s):
        return phi_b + (1 - phi_b) * np.exp(-s / lam)

    ratios = []
    for top in 0.9 - np.arange(25) * h / 8:
        phi_grid, n, m = _graded_trimmed_porosity(top, n_side, p1, profile, anchor=anchor)
        big_h = top - 2 * d
        phi = phi_b + 2 * (1 - phi_b) * lam * (np.exp(-d / lam) - np.exp(-top / 2 / lam)) / big_h
        slope = (1 - phi_b) / lam * np.exp(-d / lam)
        bound = 2 * h**2 / 24 * slope / big_h + abs(phi_b - phi) / (2 * n) + 1 / (2 * m)
        ratios.append(abs(phi_grid - phi) / bound)
    if anchor == "walls":
        assert max(ratios) < 1.0
    else:  # the artefact of the centred placement, which this test must detect
        assert max(ratios) > 2.0


def test_rounding_of_layers():
    assert layer_cells(0.02, 48) == 1 and layer_cells(0.02, 200) == 4
    assert layer_cells(0.05, 48) == 2 and layer_cells(0.05, 200) == 10
    assert layer_cells(0.05, 50) == 3  # 2.5 rounds up, not to even


def test_trim_and_pad_shapes():
    solid = np.zeros((20, 22, 18), dtype=bool)
    t = trim(solid, 2)
    assert t.shape == (16, 18, 14)
    p = pad_inlet(~t, 1, 3)
    assert p.shape == (16, 21, 14) and p[:, :3].all()
    with pytest.raises(PoreGeometryError):
        trim(solid, 9)


def _channel_solid(n=20):
    """Solid block with a straight channel along x, a closed pocket touching the inlet
    face (a dead end), and an isolated bubble."""
    solid = np.ones((n, n, n), dtype=bool)
    solid[:, 8:12, 8:12] = False  # channel through x
    solid[:6, 2:4, 2:4] = False  # pocket opening at the inlet face only (x = 0)
    solid[10:13, 15:17, 15:17] = False  # isolated bubble
    return solid


def test_connectivity_removes_isolated_and_keeps_dead_ends():
    solid = _channel_solid()
    dom = pore_geometry(solid, "x", trim_fraction=0.0, pad_fraction=0.1)
    assert dom.pad_cells == 2 and dom.trim_cells == 0 and dom.fluid.shape == (22, 20, 20)
    sample = dom.fluid[dom.sample_slices]
    assert sample[:, 8:12, 8:12].all()
    assert sample[:6, 2:4, 2:4].all()  # dead-end pocket kept
    assert not sample[10:13, 15:17, 15:17].any()  # isolated bubble removed
    assert dom.n_isolated == 12 and dom.n_dead_end == 24
    assert dom.fluid[:2].all()  # the pad is fluid


def test_dead_ends_remove():
    dom = pore_geometry(_channel_solid(), 0, 0.0, 0.1, dead_ends="remove")
    sample = dom.fluid[dom.sample_slices]
    assert not sample[:6, 2:4, 2:4].any() and sample[:, 8:12, 8:12].all()
    assert sample.sum() == 20 * 16
    assert dom.n_dead_end == 24 and dom.dead_ends == "remove"


def test_no_path_raises_naming_the_geometry():
    solid = _channel_solid()
    with pytest.raises(PoreGeometryError, match=r"solid_07\.h5, axis y.*no fluid path"):
        pore_geometry(solid, "y", 0.0, 0.1, label="results/A/pore/solid_07.h5, axis y")
    with pytest.raises(PoreGeometryError, match="all solid"):
        connect_sample(np.zeros((4, 4, 4), dtype=bool), 0, label="img")


def test_connectivity_is_six_connected():
    fluid = np.zeros((3, 3, 3), dtype=bool)
    fluid[0, 0, 0] = fluid[1, 1, 0] = fluid[2, 1, 0] = True  # edge contact only at the first
    with pytest.raises(PoreGeometryError):
        connect_sample(fluid, 0)
    fluid[1, 0, 0] = True  # face path now
    assert connect_sample(fluid, 0).fluid.sum() == 4


def test_porosity_steps_reported():
    solid = _channel_solid()
    dom = pore_geometry(solid, "x", trim_fraction=0.05, pad_fraction=0.1, grid_n=20)
    assert dom.trim_cells == 1 and dom.pad_cells == 2
    por = dom.porosity
    assert list(por) == list(POROSITY_STEPS)
    assert por["rule_I"] == pytest.approx(1 - solid.mean())
    assert por["trimmed"] == pytest.approx(1 - solid[1:-1, 1:-1, 1:-1].mean())
    n_pad = 2 * 18 * 18
    n_sample_fluid = (~solid[1:-1, 1:-1, 1:-1]).sum()
    assert por["padded"] == pytest.approx((n_pad + n_sample_fluid) / (20 * 18 * 18))
    assert por["connected_sample"] < por["trimmed"]  # the bubble is gone
    assert por["connected"] == pytest.approx(dom.fluid.mean())


def test_no_connectivity_option_keeps_bubbles():
    dom = pore_geometry(_channel_solid(), "x", 0.0, 0.0, connectivity=False)
    assert dom.dead_ends == "unchecked" and dom.pad_cells == 0
    np.testing.assert_array_equal(dom.fluid, ~_channel_solid())


def test_geometry_along_each_axis_shares_the_sample():
    rng = np.random.default_rng(3)
    solid = rng.random((24, 24, 22)) < 0.2
    doms = [pore_geometry(solid, a, 0.04, 0.1) for a in range(3)]
    assert {d.sample_shape for d in doms} == {(22, 22, 20)}
    for d in doms:
        shape = list(d.sample_shape)
        shape[d.axis] += d.pad_cells
        assert d.fluid.shape == tuple(shape)


# ------------------------------------------------------------------ artifacts


def _snapshot_file(path, rng, box_hi=(1e-3, 1e-3, 0.95e-3), n=30, load_kpa=300.0,
                   attrs=None):
    """A DEM snapshot artifact as the DEM stage writes it (flowup.dem.snapshot)."""
    box_hi = np.asarray(box_hi)
    pos, radii = _packing(rng, n, box_hi)
    walls = np.column_stack([np.zeros(3), box_hi]).reshape(-1)
    snap = Snapshot(
        ids=np.arange(1, n + 1), positions=pos, radii=radii, wall_positions=walls,
        wall_stress=np.zeros(6), target_stress=load_kpa * 1e3, load_kpa=load_kpa,
        kinetic_energy=0.0, unbalanced_force_ratio=0.0, steps=1, step=1, level=3,
        attrs=attrs or {"branch": "L", "removal_set": 0, "snap": "03"},
    )
    write_snapshot(path, snap, provenance(case="T"))
    return pos, radii, box_hi


def test_solid_and_fluid_artifacts_roundtrip(tmp_path):
    rng = np.random.default_rng(5)
    pos, radii, box_hi = _snapshot_file(tmp_path / "snap_03.h5", rng)
    snap = read_snapshot(tmp_path / "snap_03.h5")
    np.testing.assert_array_equal(snap.positions, pos)
    np.testing.assert_array_equal(snap.box_hi, box_hi)
    assert snap.load_kpa == 300.0 and 0.3 < snap.porosity < 1
    assert (snap.attrs["branch"], snap.attrs["removal_set"]) == ("L", 0)
    grid = voxel_grid(snap.box_lo, snap.box_hi, 20)
    solid = voxelize(snap.positions, snap.radii, grid)
    prov = provenance(case="T", wildcards={"snap": "03"}, config={"grid_n": 20})
    write_solid(tmp_path / "solid_03.h5", solid, grid, snap, 20, prov)
    sg = read_solid(tmp_path / "solid_03.h5")
    np.testing.assert_array_equal(sg.solid, solid)
    assert sg.voxel_size == pytest.approx((5e-5,) * 3) and sg.attrs["load_kpa"] == 300.0
    assert sg.attrs["branch"] == "L" and sg.attrs["removal_set"] == 0
    assert sg.porosity == pytest.approx(1 - solid.mean())
    art = read_artifact(tmp_path / "solid_03.h5")
    assert art.units["voxel_size"] == "m" and art.attrs["snapshot_porosity"] == snap.porosity
    assert art.attrs["grid_anchor"] == "centre" and art.units["slip"] == "m"
    # the centred grid is uniform: seam = n on every axis, slip 0
    np.testing.assert_array_equal(art["seam"], [20, 20, 19])
    np.testing.assert_array_equal(art["slip"], np.zeros(3))

    dom = pore_geometry(sg.solid, "z", 0.05, 0.1, grid_n=20)
    write_fluid(tmp_path / "fluid_03_z.h5", dom, sg.voxel_size, sg.origin,
                attrs={"load_kpa": 300.0}, provenance_attrs=prov)
    fa = read_fluid(tmp_path / "fluid_03_z.h5")
    np.testing.assert_array_equal(fa.fluid, dom.fluid)
    assert fa.axis == 2 and fa.pad_cells == 2 and fa.trim_cells == 1
    assert fa.porosity == pytest.approx(dom.porosity)
    h = sg.voxel_size[0]
    assert fa.voxel_size == sg.voxel_size and art.data["voxel_size"].shape == (3,)
    assert fa.origin == pytest.approx(sg.origin + np.array([h, h, h - 2 * h]))
    assert fa.attrs["sample_shape"].tolist() == list(dom.sample_shape)


def test_snapshot_reader_checks_the_spheres_and_the_box(tmp_path):
    rng = np.random.default_rng(2)
    _snapshot_file(tmp_path / "snap_04.h5", rng, box_hi=(1e-3, 1e-3, 0.96e-3), n=20,
                   load_kpa=400.0, attrs={"branch": "U", "removal_set": 0, "snap": "04"})
    out = read_snapshot(tmp_path / "snap_04.h5")
    assert out.load_kpa == 400.0 and out.attrs["branch"] == "U"
    np.testing.assert_allclose(out.box_hi, [1e-3, 1e-3, 0.96e-3])
    art = read_artifact(tmp_path / "snap_04.h5")
    data = {k: (v, art.units[k]) for k, v in art.data.items()}
    bad = dict(data, radii=(np.ones(3), "m"))
    write_artifact(tmp_path / "bad_radii.h5", bad, attrs=dict(art.attrs))
    with pytest.raises(ArtifactError, match=r"bad_radii\.h5: positions \(20, 3\) and radii"):
        read_snapshot(tmp_path / "bad_radii.h5")
    walls = np.array([0.0, 1e-3, 0.0, 1e-3, 1e-3, 0.0])
    write_artifact(tmp_path / "bad_box.h5", dict(data, wall_positions=(walls, "m")),
                   attrs=dict(art.attrs))
    with pytest.raises(ArtifactError, match=r"bad_box\.h5: wall_positions .* invalid"):
        read_snapshot(tmp_path / "bad_box.h5")
    grid = voxel_grid(out.box_lo, out.box_hi, 25)
    assert grid.shape == (25, 25, 24)


def test_old_snapshot_names_warn_and_give_the_dem_reader():
    import flowup.pore.io as pio
    from flowup.dem import snapshot

    with pytest.warns(FutureWarning, match="use flowup.dem.snapshot.read_snapshot"):
        assert pio.read_snapshot is snapshot.read_snapshot
    with pytest.warns(FutureWarning, match="use flowup.dem.snapshot.Snapshot"):
        assert pio.SphereSnapshot is snapshot.Snapshot
    with pytest.raises(AttributeError):
        pio.no_such_name  # noqa: B018
