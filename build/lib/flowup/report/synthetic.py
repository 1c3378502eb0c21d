"""Small synthetic artifacts following the stage contracts (tests, demos, docs).

:func:`make_results_tree` writes a complete miniature ``results/`` tree -- DEM snapshots,
rule-I grids, Stokes solves, fit tables and fits, Biot studies -- with plausible numbers
(porosity falling with load, ``K ~ eta^7``), in seconds.  Nothing here is a result.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from flowup.io import provenance, write_artifact

LOADS = (100, 200, 300, 400, 500, 400, 300, 200, 100)


def levels(loads: Sequence[float] = LOADS) -> list[tuple[str, float, str]]:
    peak = int(np.argmax(loads))
    return [(f"{i + 1:02d}", float(x), "L" if i <= peak else "U") for i, x in enumerate(loads)]


def porosity_of(load: float, branch: str, eta0: float = 0.385) -> float:
    """Porosity falling with load, unloading slightly below loading (hysteresis)."""
    return eta0 - 1.7e-5 * (load - 100.0) - (0.0012 if branch == "U" else 0.0)


def table_frame(
    case: str,
    loads: Sequence[float] = LOADS,
    seed: int = 0,
    k_scale: float = 1.0,
    not_converged: Sequence[str] = (),
    removal: Sequence[tuple[float, int, float]] = (),
) -> pd.DataFrame:
    """A fit table in the stage's canonical columns (SI: K in m^2/(Pa s), mu = 1 Pa s).

    ``removal`` rows (load, set, porosity) make a derived case instead of levels.
    """
    rng = np.random.default_rng(seed)
    rows = []
    entries = ([(f"{i + 1:02d}r{s}", load, "L", s, eta) for i, (load, s, eta) in
                enumerate(removal)] if removal else
               [(snap, load, br, 0, porosity_of(load, br)) for snap, load, br in levels(loads)])
    for snap, load, br, rs, eta in entries:
        k_paper = k_scale * 9.5e-7 * (eta / 0.385) ** 7
        diag = k_paper * (1 + 0.03 * rng.standard_normal(3)) / 1e4  # grain scaling, mu = 1
        row = {"case": case, "snap": snap, "load_kpa": load, "branch": br, "removal_set": rs,
               "porosity": eta}
        for i in range(3):
            for j in range(3):
                row[f"K{i + 1}{j + 1}"] = diag[i] if i == j else 1e-3 * diag[0] * rng.random()
        conv = snap not in not_converged
        row.update(converged=conv, converged_x=conv, converged_y=True, converged_z=True)
        rows.append(row)
    return pd.DataFrame(rows)


def write_ck_fit(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """``ck_fit.json`` (+ ``.h5``) of ``table`` from the fit stage's own code."""
    from flowup.fit import fit_table
    from flowup.fit.io import write_fit

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_fit(fit_table(table), p, p.with_suffix(".h5"))
    return p


def write_snapshot(path: str | os.PathLike, n: int = 60, seed: int = 0, load: float = 100.0,
                   branch: str = "L", box: float = 1.0e-3) -> Path:
    """A DEM snapshot: ``n`` random spheres in a cube of edge ``box`` (m), written by the
    DEM stage's writer (:func:`flowup.dem.snapshot.write_snapshot`)."""
    from flowup.dem import snapshot as dem_snapshot

    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.06, 0.12, n) * box
    pos = rng.uniform(0.1 * box, 0.9 * box, (n, 3))
    snap = dem_snapshot.Snapshot(
        ids=np.arange(1, n + 1), positions=pos, radii=radii,
        wall_positions=np.array([0.0, box] * 3), wall_stress=np.full(6, load * 1e3),
        target_stress=load * 1e3, load_kpa=load, kinetic_energy=0.0,
        unbalanced_force_ratio=0.0, steps=0, step=0, level=0, attrs={"branch": branch})
    dem_snapshot.write_snapshot(path, snap, provenance(case="synthetic"))
    return Path(path)


def solid_of(n: int = 12, seed: int = 0) -> np.ndarray:
    """A bool (n, n, n) grid of a few overlapping balls (True = solid)."""
    rng = np.random.default_rng(seed)
    idx = (np.indices((n, n, n)) + 0.5) / n
    solid = np.zeros((n, n, n), bool)
    for _ in range(8):
        c = rng.uniform(0.1, 0.9, 3)
        solid |= ((idx - c[:, None, None, None]) ** 2).sum(0) < rng.uniform(0.12, 0.2) ** 2
    return solid


def write_stokes(path: str | os.PathLike, n: int = 12, axis: int = 0, seed: int = 0,
                 converged: bool = True, voxel_size: float = 1.0e-4) -> Path:
    """A Stokes artifact with the contract's datasets (a plausible, not solved, field)."""
    fluid = ~solid_of(n, seed)
    rng = np.random.default_rng(seed)
    shape = fluid.shape
    faces = []
    for a in range(3):
        fshape = list(shape)
        fshape[a] += 1
        pad = [(0, 0)] * 3
        pad[a] = (1, 1)
        f = np.pad(fluid, pad)
        sl_lo = [slice(None)] * 3
        sl_hi = [slice(None)] * 3
        sl_lo[a], sl_hi[a] = slice(0, -1), slice(1, None)
        open_face = f[tuple(sl_lo)] & f[tuple(sl_hi)]
        base = 1.0 if a == axis else 0.1
        faces.append(np.where(open_face, base * rng.uniform(0.2, 1.0, fshape), 0.0))
    x = (np.arange(shape[axis]) + 0.5) / shape[axis]
    p = np.broadcast_to(np.expand_dims(1.0 - x, [d for d in range(3) if d != axis]), shape)
    p = np.where(fluid, p, 0.0)
    return write_artifact(
        path,
        {"pressure": (p, "Pa"), "velocity/x": (faces[0], "m/s"),
         "velocity/y": (faces[1], "m/s"), "velocity/z": (faces[2], "m/s"),
         "fluid": (fluid, "bool"), "residual_history": (np.logspace(0, -9, 10), "1")},
        attrs={"converged": converged, "residual": 1e-9 if converged else 1e-3,
               "iterations": 40, "axis": axis, "voxel_size": voxel_size},
        provenance_attrs=provenance(case="synthetic"),
    )


def write_solid(path: str | os.PathLike, n: int = 12, seed: int = 0) -> Path:
    return write_artifact(path, {"solid": (solid_of(n, seed), "bool"),
                                 "voxel_size": (1.0e-4, "m"), "origin": (np.zeros(3), "m")},
                          provenance_attrs=provenance(case="synthetic"))


def write_biot(h5_path: str | os.PathLike, study: str = "ex61_ck0", M: int = 10,
               tau: float = 0.1) -> tuple[Path, Path]:
    """A Biot study (``.h5`` profiles + ``.json`` metrics): the shipped example ``study``
    run on a coarse grid (``M`` cells, step ``tau``) and written by the stage's writers."""
    import yaml

    from flowup.biot import load_study
    from flowup.biot.io import write_metrics, write_result
    from flowup.data import biot_examples_dir

    cfg = yaml.safe_load((biot_examples_dir() / f"{study}.yaml").read_text())
    st = load_study({**cfg, "M": M, "tau": tau})
    res = st.run()
    h5 = Path(h5_path)
    prov = provenance(case="synthetic")
    write_result(res, h5, prov, st.config)
    js = write_metrics(res, h5.with_suffix(".json"), prov, name=st.name)
    return h5, js


def make_results_tree(
    root: str | os.PathLike,
    cases: Sequence[str] = ("A", "C"),
    derived: tuple[str, str] | None = ("D.r", "A"),
    n: int = 12,
) -> Path:
    """A miniature results tree; returns ``root/results``.

    The first case gets snapshots, grids and Stokes solves for its first and peak levels
    (snapshot 01, axis y, not converged); every case gets a table and a fit.
    """
    res = Path(root) / "results"
    for k, case in enumerate(cases):
        t = table_frame(case, seed=k, k_scale=0.35 if case == "C" else 1.0,
                        not_converged=("02",) if k == 0 else ())
        (res / case / "fit").mkdir(parents=True, exist_ok=True)
        t.to_csv(res / case / "fit" / "table.csv", index=False)
        write_ck_fit(t, res / case / "fit" / "ck_fit.json")
        if k == 0:
            for snap, load, br in levels():
                write_snapshot(res / case / "dem" / f"snap_{snap}.h5", seed=int(snap),
                               load=load, branch=br)
            for snap in ("01", "05"):
                write_solid(res / case / "pore" / f"solid_{snap}.h5", n)
                for a, ax in enumerate("xyz"):
                    write_stokes(res / case / "flow" / f"stokes_{snap}_{ax}.h5", n, a,
                                 seed=int(snap), converged=not (snap == "01" and ax == "y"))
    if derived is not None:
        case, parent = derived
        rem = [(load, s, porosity_of(load, "L") + 0.012 + 0.03 * (s - 1))
               for load in (100, 500) for s in (1, 2, 3)]
        t = table_frame(case, removal=rem, seed=7)
        (res / case / "fit").mkdir(parents=True, exist_ok=True)
        t.to_csv(res / case / "fit" / "table.csv", index=False)
        write_ck_fit(t, res / case / "fit" / "ck_fit.json")
    from flowup.biot.study import example_names

    for study in example_names():
        write_biot(res / "biot" / "examples" / f"{study}.h5", study)
    for case in cases:
        write_biot(res / "biot" / "cases" / f"{case}.h5", "ex61_ck7")
    return res


def write_paper_reference(directory: str | os.PathLike) -> Path:
    """A miniature copy of the paper's reference CSVs (same columns and scale factors)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "paper_upscaling.csv").write_text(
        "case,load_kPa,phase,porosity,K11_e7,K22_e7,K33_e7\n"
        "A,100,L,0.385195,9.75,9.48,9.30\n"
        "A,200,L,0.382732,9.25,8.83,8.98\n"
        "A,300,L,0.380655,9.30,8.63,8.75\n"
        "A,200,U,0.381185,9.00,8.64,8.70\n"
        "A,100,U,0.384485,9.28,9.20,9.16\n"
        "C,100,L,0.380594,3.26,3.44,3.23\n"
    )
    (directory / "paper_upscaling_removed.csv").write_text(
        "case,load_kPa,removal_set,porosity,K11_e7,K22_e7,K33_e7\n"
        "D.r,100,1,0.391437,9.61,11.2,9.88\n"
        "D.r,100,2,0.415988,13.3,13.7,13.9\n"
    )
    (directory / "paper_ck_fits.csv").write_text(
        "case,C1_e3,alpha1,C2_e7,alpha2,eta0\nA,0.329,6.14,9.51,6.61,0.385195\n"
    )
    (directory / "paper_biot_table3.csv").write_text(
        "alpha_CK,u_inf_at_t3,p_inf_at_t3,eta_min_at_t3,eta_max_at_t3,T_eq\n"
        "0,0.957264,599.713,0.345280,0.350900,8.56\n"
        "5,0.972214,617.497,0.345138,0.350913,8.58\n"
        "7,0.978359,625.019,0.345078,0.350918,8.59\n"
    )
    (directory / "paper_biot_table4.csv").write_text(
        "lambda_e7_Pa,mu_e7_Pa,u_mm,p_kPa,eta_min,eta_max\n"
        "2.8846,1.9231,0.978359,625.019,0.3451,0.3509\n"
        "1.5,1.0,1.882993,626.0367,0.4927,0.5014\n"
        "6.0,4.0,0.462791,605.9685,0.4982,0.5003\n"
    )
    return directory
