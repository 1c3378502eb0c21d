"""The two conventions (as-printed | hybge-flow3d): clean-up, upscaling formula, config."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import flowup.config as fcfg
from flowup.pore import PoreGeometryError, pore_geometry
from flowup.pore.cleanup import clean_domain, close_thin_channels, hybge_cleanup, remove_dead_pores
from flowup.upscale import SolveFields, upscale
from flowup.upscale.hybge import hybge_averages, upscale_hybge, upscale_with


# --- reference transcriptions of the C++ loops (tests only) ---------------------------------
def geo_sanity_loop(solid: np.ndarray) -> np.ndarray:
    """hgf::mesh::geo_sanity literally: in-place sweeps (z, y, x order) until no change."""
    g = solid.copy()
    n = g.shape
    while True:
        changed = 0
        for i in range(n[0]):
            for j in range(n[1]):
                for k in range(n[2]):
                    if g[i, j, k]:
                        continue
                    idx = [i, j, k]
                    for d in range(3):
                        lo, hi = list(idx), list(idx)
                        lo[d] -= 1
                        hi[d] += 1
                        if idx[d] == 0:
                            hit = g[tuple(hi)]
                        elif idx[d] == n[d] - 1:
                            hit = g[tuple(lo)]
                        else:
                            hit = g[tuple(lo)] and g[tuple(hi)]
                        if hit:
                            g[i, j, k] = True
                            changed += 1
        if not changed:
            return g


def averages_loop(p, u, fluid, h, axis_m, r=0.09):
    """compute_averages_{x,y,z} of multiscale_flow.cpp, face by face."""
    n = fluid.shape
    L = [nd * h for nd in n]
    lo = [r * Ld for Ld in L]
    hi = [Ld - r * Ld for Ld in L]
    mid = 0.5 * (lo[axis_m] + hi[axis_m])
    midrange = 0.5 * (hi[axis_m] + mid) - 0.5 * (mid + lo[axis_m])
    p1 = p2 = v = 0.0
    c1 = c2 = 0
    for idx in np.ndindex(*u.shape):
        k = idx[axis_m]
        if k == 0 or k == n[axis_m]:
            continue
        left = list(idx)
        left[axis_m] -= 1
        if not (fluid[tuple(left)] and fluid[idx]):
            continue
        coords = [(idx[d] + 0.5) * h for d in range(3)]
        coords[axis_m] = k * h
        if not all(lo[d] < coords[d] < hi[d] for d in range(3)):
            continue
        pr = 0.5 * (p[tuple(left)] + p[idx])
        if coords[axis_m] < mid:
            p1 += pr
            c1 += 1
        else:
            p2 += pr
            c2 += 1
        v += u[idx]
    v /= c1 + c2
    g = (p1 / c1 - p2 / c2) / midrange
    phi = fluid.sum() / fluid.size
    return v, g, phi


# --- clean-up ---------------------------------------------------------------------------------
def channel(width: int, n: int = 9) -> np.ndarray:
    """Solid block with a straight square channel of `width` along x (fluid = True)."""
    fluid = np.zeros((n, n, n), dtype=bool)
    a = (n - width) // 2
    fluid[:, a:a + width, a:a + width] = True
    return fluid


def test_one_voxel_channel_closes_two_voxel_channel_stays():
    solid, _ = close_thin_channels(~channel(1))
    assert solid.all()
    solid2, sweeps = close_thin_channels(~channel(2))
    assert np.array_equal(solid2, ~channel(2)) and sweeps == 0


def test_face_rule_closes_a_face_cell_with_solid_inward():
    fluid = channel(3)
    fluid[0, 0, 0] = True  # corner cell on three faces, solid inward along x, y and z
    fluid[4, 0, 4] = True  # on the face y = 0 with solid inward (y = 1)
    solid, _ = close_thin_channels(~fluid)
    assert solid[0, 0, 0] and solid[4, 0, 4]
    # channel cells on the inlet face x = 0 stay: their inward neighbour x = 1 is fluid
    assert not solid[0, 3:6, 3:6].any()


def test_a_face_cell_with_fluid_inward_stays():
    fluid = np.zeros((6, 6, 6), dtype=bool)
    fluid[:, 1:5, 1:5] = True
    fluid[2:4, 0, 2:4] = True  # on the face y = 0, its inward neighbour (y = 1) is fluid
    solid, _ = close_thin_channels(~fluid)
    assert not solid[2:4, 0, 2:4].any()


def test_closing_propagates_to_a_fixed_point():
    # a 2-wide channel whose one-voxel side branch closes first; then the cell it left
    # between solids closes in the next sweep
    fluid = np.zeros((7, 7, 7), dtype=bool)
    fluid[:, 2:4, 2:4] = True
    fluid[3, 4:6, 2] = True  # one-voxel branch along y
    solid, sweeps = close_thin_channels(~fluid)
    assert solid[3, 4:6, 2].all() and not solid[:, 2:4, 2:4].any()
    assert sweeps >= 1
    # nothing left to close
    again, more = close_thin_channels(solid)
    assert more == 0 and np.array_equal(again, solid)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_vectorised_fixed_point_equals_the_cpp_in_place_sweep(seed):
    rng = np.random.default_rng(seed)
    solid = rng.random((7, 8, 6)) < 0.35
    ours, _ = close_thin_channels(solid)
    assert np.array_equal(ours, geo_sanity_loop(solid))
    assert not np.array_equal(ours, solid)  # the random grid did change


def test_inputs_are_not_modified():
    fluid = channel(1)
    keep = fluid.copy()
    hybge_cleanup(fluid)
    assert np.array_equal(fluid, keep)


def test_dead_pores_removed_by_bounding_box():
    fluid = np.zeros((8, 8, 8), dtype=bool)
    fluid[:, 3:5, 3:5] = True  # spans x only
    assert not remove_dead_pores(fluid).any()
    cross = fluid.copy()
    cross[3:5, :, 3:5] = True
    cross[3:5, 3:5, :] = True  # the same component now spans all six faces
    island = np.zeros_like(cross)
    island[1:3, 0:2, 0:2] = True  # separate component in a corner
    kept = remove_dead_pores(cross | island)
    assert np.array_equal(kept, cross)


def test_clean_domain_on_a_padded_domain_and_no_path_error():
    solid = ~np.pad(channel(2, 12)[:, 1:-1, 1:-1], 0)
    dom = pore_geometry(solid, "x", trim_fraction=0, pad_fraction=0.2, grid_n=12)
    clean = clean_domain(dom, "hybge-flow3d", voxels_per_diameter=9.0)
    assert clean.cleanup == "hybge-flow3d" and clean.fluid.sum() == dom.fluid.sum()
    assert clean.porosity["cleanup_domain"] == pytest.approx(dom.fluid.mean())
    assert clean_domain(dom, "none") is dom
    thin = pore_geometry(~channel(1, 12), "x", trim_fraction=0, pad_fraction=0.2, grid_n=12)
    with pytest.raises(PoreGeometryError, match=r"case 'A', snapshot 01.*axis x.*4\.6 voxels"):
        clean_domain(thin, "hybge-flow3d", label="case 'A', snapshot 01",
                     voxels_per_diameter=4.6)


# --- upscaling formula ------------------------------------------------------------------------
def random_solve(seed, shape=(14, 12, 11), h=1e-4):
    rng = np.random.default_rng(seed)
    fluid = rng.random(shape) < 0.7
    p = np.where(fluid, rng.normal(size=shape) - np.arange(shape[0])[:, None, None], np.nan)
    u = []
    for d in range(3):
        s = list(shape)
        s[d] += 1
        u.append(rng.normal(size=s) + (1.0 if d == 0 else 0.0))
    return p, u, fluid, h


@pytest.mark.parametrize("m", [0, 1, 2])
def test_hybge_averages_equal_the_cpp_face_loop(m):
    p, u, fluid, h = random_solve(3)
    avg = hybge_averages(p, u, fluid, h, inset=0.09)
    v, g, phi = averages_loop(p, u[m], fluid, h, m)
    assert avg.fluid_fraction == pytest.approx(phi)
    assert avg.velocity[m] == pytest.approx(phi * v, rel=1e-12)
    assert avg.pressure_gradient[m] == pytest.approx(-g, rel=1e-12)


def slit(n=(40, 12, 10), G=3.0, h=1.0e-4):
    """Plane Poiseuille flow along x between solid rows y = 0 and y = ny - 1 (exact MAC
    fields: linear pressure, parabolic u on the faces, v = w = 0)."""
    nx, ny, nz = n
    fluid = np.ones(n, dtype=bool)
    fluid[:, [0, ny - 1], :] = False
    b = (ny - 2) * h  # gap
    y = (np.arange(ny) - 0.5) * h  # cell-centre distance from the lower wall (at 1 h)
    prof = np.where(fluid[0, :, 0], G / 2 * y * (b - y), 0.0)  # mu = 1
    x = (np.arange(nx) + 0.5) * h
    p = np.where(fluid, -G * x[:, None, None], np.nan)
    u = [np.broadcast_to(prof[None, :, None], (nx + 1, ny, nz)).copy(),
         np.zeros((nx, ny + 1, nz)), np.zeros((nx, ny, nz + 1))]
    return p, u, fluid, h, prof, G


def test_eq19_and_hybge_on_a_slit_against_closed_forms():
    p, u, fluid, h, prof, G = slit()
    nx, ny, nz = fluid.shape
    s = SolveFields(p, tuple(u), fluid, 0, h, pad_cells=0)
    eq19 = upscale([s], inset=0.09)
    box = eq19.inset_box
    # eq. 19: superficial mean over the inset (0 in the solid) over the exact gradient
    expect19 = prof[box[1]].mean() / G
    assert eq19.K_diag[0] == pytest.approx(expect19, rel=1e-12)
    hy = upscale_hybge([s], inset=0.09)
    # hybge: phi (whole domain) * mean u over the faces whose centres are in the inset
    # (lateral cells: centres in (0.09 n, 0.91 n)) / ((P1 - P2) / dX)
    ys = np.flatnonzero(((np.arange(ny) + 0.5) > 0.09 * ny) & ((np.arange(ny) + 0.5) < 0.91 * ny))
    ys = [j for j in ys if fluid[0, j, 0]]
    k = np.arange(1, nx)
    k = k[(k > 0.09 * nx) & (k < 0.91 * nx)]
    # face pressure at x = k h is -G k h exactly; halves split at nx / 2
    dp = G * h * (k[k >= nx / 2].mean() - k[k < nx / 2].mean())
    dX = 0.5 * (nx - 2 * 0.09 * nx) * h
    phi = fluid.mean()
    expect = phi * prof[ys].mean() * dX / dp
    assert hy.K_diag[0] == pytest.approx(expect, rel=1e-12)
    # the two conventions differ by the porosity weighting and the lateral face inset
    assert hy.K_diag[0] / eq19.K_diag[0] == pytest.approx(expect / expect19, rel=1e-12)
    assert upscale_with("hybge-flow3d", [s]).K_diag[0] == hy.K_diag[0]
    with pytest.raises(ValueError, match="formula"):
        upscale_with("eq20", [s])


def test_hybge_on_a_solved_duct_is_consistent_with_the_face_loop():
    from flowup.flow import solve_stokes

    fluid = np.ones((16, 7, 7), dtype=bool)
    fluid[7:9, 2:5, 2:5] = False  # an obstacle in the duct
    fluid[3, 0, 0] = False
    res = solve_stokes(fluid, 0, voxel_size=1.0, wall_treatment="reflect")
    assert res.converged
    up = upscale_hybge([SolveFields(res.pressure, tuple(res.velocity), fluid, 0, 1.0)])
    v, g, phi = averages_loop(res.pressure, res.velocity[0], fluid, 1.0, 0)
    assert up.K_diag[0] == pytest.approx(phi * v / g, rel=1e-10)
    assert up.averages[0].fluid_fraction == pytest.approx(phi) and 0 < up.K_diag[0]


# --- configuration ----------------------------------------------------------------------------
def config(**over):
    cfg = {
        "profile": "quick",
        "profiles": {"quick": {"box_length": 4.64e-3, "grid_n": 48},
                     "paper": {"box_length": 1e-2, "grid_n": 200,
                               "conventions": "hybge-flow3d"}},
        "defaults": {"dem": {"loads_kpa": [100, 200, 100]}},
        "cases": {"A": {}, "B": {"base": "A"}, "D.r": {"derived_from": "A", "removal": {
            "loads_kpa": [100], "porosity_targets": [0.4]}}},
    }
    defaults = over.pop("defaults", {})
    cfg.update(copy.deepcopy(over))
    cfg["defaults"].update(defaults)
    return cfg


def keys(case):
    return (case["conventions"], case["pore"]["cleanup"], case["flow"]["wall"],
            case["upscale"]["formula"])


def test_conventions_resolution_order():
    quick = fcfg.resolve_cases(config())
    assert keys(quick["A"]) == ("as-printed", "none", "corner_zero", "eq19")
    paper = fcfg.resolve_cases(config(profile="paper"))
    assert {keys(c) for c in paper.values()} == {
        ("hybge-flow3d", "hybge-flow3d", "reflect", "hybge-flow3d")}
    # defaults over profile; base chain and derived_from inherit; the case over its base
    c = config(profile="paper", defaults={"conventions": "as-printed"})
    c["cases"]["B"]["conventions"] = "hybge-flow3d"
    r = fcfg.resolve_cases(c)
    assert keys(r["A"])[0] == "as-printed" and keys(r["D.r"])[0] == "as-printed"
    assert keys(r["B"])[0] == "hybge-flow3d"
    # an explicit stage key wins over conventions, also when inherited through base
    c = config(profile="paper")
    c["cases"]["A"]["flow"] = {"wall": "corner_zero"}
    r = fcfg.resolve_cases(c)
    assert r["B"]["flow"]["wall"] == "corner_zero" and r["B"]["pore"]["cleanup"] == "hybge-flow3d"
    assert r["B"]["conventions"].startswith("mixed(")
    # an unset key of the base is filled from the child's own conventions
    c = config()
    c["cases"]["B"]["conventions"] = "hybge-flow3d"
    assert keys(fcfg.resolve_cases(c)["B"])[1:] == ("hybge-flow3d", "reflect", "hybge-flow3d")


def test_conventions_errors_name_the_key():
    with pytest.raises(fcfg.ConfigError, match=r"case 'A', key 'conventions'.*not one of"):
        fcfg.resolve_cases(config(cases={"A": {"conventions": "hybge"}}))
    with pytest.raises(fcfg.ConfigError, match=r"comparison.snapshots.*'07'"):
        fcfg.resolve_cases(config(cases={"A": {"comparison": {"snapshots": ["07"]}}}))


def test_with_conventions_and_comparison_grid():
    r = fcfg.resolve_cases(config(cases={"A": {"comparison": {"snapshots": ["01"],
                                                               "grid_n": 96}}}))
    a = r["A"]
    assert fcfg.comparison_grid_n(a) == 96
    h = fcfg.with_conventions(a, "hybge-flow3d", 96)
    assert keys(h) == ("hybge-flow3d", "hybge-flow3d", "reflect", "hybge-flow3d")
    assert h["pore"]["grid_n"] == 96 and a["pore"]["grid_n"] == 48


# --- artifacts, fit table, summary ------------------------------------------------------------
def test_K_artifacts_record_conventions_through_table_and_summary(tmp_path):

    from flowup.fit.io import build_table, record_from_conductivity
    from flowup.report.paper import load_reference
    from flowup.report.summary import Document, conventions_comparison
    from flowup.upscale.io import (
        SolveInfo,
        read_comparison_table,
        read_conductivity,
        write_comparison,
        write_conductivity,
    )

    p, u, fluid, h, _, _ = slit()
    s = SolveFields(p, tuple(u), fluid, 0, h)
    info = {0: SolveInfo(converged=True, residual=1e-9)}
    snap = {"snap": "01", "load_kpa": 100.0, "branch": "L", "removal_set": 0}
    paths = []
    for conv, formula in (("as-printed", "eq19"), ("hybge-flow3d", "hybge-flow3d")):
        path = tmp_path / f"K_{conv}.h5"
        write_conductivity(path, upscale_with(formula, [s]), info, porosity=0.36,
                           viscosity=1.0, box_length=40 * h, inset=0.09, snapshot=snap,
                           formula=formula, conventions=conv)
        paths.append(path)
    arts = [read_conductivity(q) for q in paths]
    assert [a.attrs["conventions"] for a in arts] == ["as-printed", "hybge-flow3d"]
    assert np.isnan(arts[0]["porosity_domain"]).all()
    assert arts[1]["porosity_domain"][0] == pytest.approx(fluid.mean())
    table = build_table([record_from_conductivity(q, "A") for q in paths])
    assert list(table["conventions"]) == ["as-printed", "hybge-flow3d"]
    assert table.columns[-1] == "conventions"
    assert list(table["boundary"]) == ["staircase", "staircase"]  # write_conductivity's default
    comp = write_comparison(tmp_path / "c.h5", tmp_path / "c.csv", arts)
    k = [a["K_diag"][0] for a in arts]
    assert comp["K11_factor"].tolist() == pytest.approx([1.0, k[1] / k[0]])
    assert comp["grid_n"].tolist() == [40, 40]
    back = read_comparison_table(tmp_path / "c.csv")
    assert back["K11"].tolist() == pytest.approx(comp["K11"].tolist(), rel=1e-9)
    doc = Document("t")
    doc.add(conventions_comparison({"A": back}, load_reference()))
    md = doc.to_markdown()
    assert "hybge-flow3d" in md and "as-printed" in md
    # the paper's K11 of A at 100 kPa (L) is in the ratio column: K / 9.75e-7
    assert f"{comp['K11'][1] / 9.75e-7:.3f}" in md


def test_comparison_grid_from_the_profile_and_chosen_per_case():
    c = config(cases={"A": {"comparison": {"snapshots": ["01"]}}, "B": {"base": "A"}})
    c["profiles"]["quick"]["comparison_grid_n"] = 96
    r = fcfg.resolve_cases(c)
    assert fcfg.comparison_grid_n(r["A"]) == 96
    assert r["B"]["comparison"]["snapshots"] == []  # not inherited through base
    c["profile"] = "paper"  # no comparison_grid_n there: the case grid
    assert fcfg.comparison_grid_n(fcfg.resolve_cases(c)["A"]) == 200
