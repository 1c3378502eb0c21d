"""The conductivity artifact ``results/{case}/upscale/K_{snap}.h5``.

Datasets (units in brackets)
    ``K`` (3, 3) [m^2/(Pa s)]: full tensor (NaN off the diagonal unless all three axes were
    solved); ``K_diag`` (3,) [m^2/(Pa s)]: the paper's ``K_ii``; ``K_paper``,
    ``K_diag_paper`` [cm^2/(Pa s)]: the same in the paper's units (viscosity 1 Pa s, the
    physical geometry: the paper's 1 cm box holds grains of flowup's radii, so
    ``K_paper = 1e4 K viscosity`` with no rescaling by the box edge;
    :func:`flowup.fit.units.to_paper_units`); ``porosity`` [1]: rule-I
    porosity of the trimmed sample (the pre-processing porosity, before the connectivity
    step; the same for every axis); ``porosity_rule_I`` [1]: porosity of the whole rule-I
    grid (before trimming); ``porosity_connected`` (3,) [1]: porosity of the sample
    after the connectivity step, per flow axis; ``porosity_inset`` (3,) [1]: fluid fraction
    of the inset box per solve (``flow.boundary: cutcell``: the fraction of its cells that
    carry a pressure, fluid volume fraction >= ``phi_min``, about 0.50 against the rule-I
    0.36 at 200^3 on case A; K does not use it); ``solved``, ``converged`` (3,) [bool];
    ``residual``, ``iterations``, ``seconds`` (3,); ``velocity_mean`` (3, 3) [m/s]
    (``[j, i] = v_j^(i)``);
    ``pressure_gradient`` (3, 3) [Pa/m] (``[m, i]``); ``centroid_distance`` (3,) [m];
    ``porosity_domain`` (3,) [1]: fluid fraction of each solve's whole padded domain (the
    ``phi`` of ``upscale.formula: hybge-flow3d``; NaN for eq19); ``voxel_size`` (3,) [m]:
    the cell edges ``(h_x, h_y, h_z)`` (artifacts written before per-axis spacing have a
    scalar root attribute ``voxel_size`` instead; :func:`flowup.pore.io.voxel_size_of`
    reads both).
Root attributes
    ``load_kpa``, ``branch``, ``removal_set``, ``snap``, ``axes`` (solved, "xyz" letters),
    ``all_converged``, ``viscosity`` [Pa s], ``box_length`` [m] (edge
    used for the paper units), ``inset``, ``inset_box`` (sample indices), ``sample_shape``,
    ``asymmetry``, ``condition``, ``formula`` (``upscale.formula``), ``conventions``
    (label of the chain's conventions: ``as-printed``, ``hybge-flow3d`` or ``mixed(...)``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flowup.fit.units import PAPER_BOX_LENGTH, PAPER_UNITS, SI_UNITS, to_paper_units
from flowup.io import read_artifact, read_csv_table, write_artifact, write_atomic
from flowup.pore.geometry import AXIS_NAMES
from flowup.pore.io import voxel_size_of
from flowup.upscale.darcy import Upscaled


@dataclass(frozen=True)
class SolveInfo:
    """Solver diagnostics of one axis (stored per axis in the K artifact)."""

    converged: bool
    residual: float
    iterations: int = 0
    seconds: float = float("nan")
    porosity_connected: float = float("nan")


def conductivity_datasets(
    up: Upscaled,
    info: Mapping[int, SolveInfo],
    porosity: float,
    viscosity: float,
    box_length: float,
    porosity_rule_I: float = float("nan"),
    formula: str = "eq19",
) -> dict[str, tuple[Any, str]]:
    """The datasets of a K artifact (also used by the CLI's JSON).

    With ``formula="hybge-flow3d"`` the averages' fluid fraction is the whole padded
    domain's (``porosity_domain``, the ``phi`` of the formula) and ``porosity_inset`` is
    NaN; with ``"eq19"`` it is the inset's and ``porosity_domain`` is NaN.
    """
    solved = np.zeros(3, dtype=bool)
    conv = np.zeros(3, dtype=bool)
    res = np.full(3, np.nan)
    its = np.zeros(3, dtype=np.int64)
    secs = np.full(3, np.nan)
    pconn = np.full(3, np.nan)
    pins = np.full(3, np.nan)
    pdom = np.full(3, np.nan)
    dist = np.full(3, np.nan)
    for a, s in info.items():
        solved[a] = True
        conv[a] = bool(s.converged)
        res[a] = float(s.residual)
        its[a] = int(s.iterations)
        secs[a] = float(s.seconds)
        pconn[a] = float(s.porosity_connected)
    for a, avg in up.averages.items():
        (pdom if formula == "hybge-flow3d" else pins)[a] = avg.fluid_fraction
        dist = avg.centroid_distance
    c = up.conductivity
    return {
        "K": (c.K, SI_UNITS),
        "K_diag": (c.K_diag, SI_UNITS),
        # Physical comparison: flowup's radii are the paper's, so the same grains need no
        # geometric rescaling whatever the box (docs/upscale.md, "Units").
        "K_paper": (to_paper_units(c.K, PAPER_BOX_LENGTH, viscosity), PAPER_UNITS),
        "K_diag_paper": (to_paper_units(c.K_diag, PAPER_BOX_LENGTH, viscosity), PAPER_UNITS),
        "porosity": (float(porosity), "1"),
        "porosity_rule_I": (float(porosity_rule_I), "1"),
        "porosity_connected": (pconn, "1"),
        "porosity_inset": (pins, "1"),
        "porosity_domain": (pdom, "1"),
        "solved": (solved, "bool"),
        "converged": (conv, "bool"),
        "residual": (res, "1"),
        "iterations": (its, "1"),
        "seconds": (secs, "s"),
        "velocity_mean": (c.velocity, "m/s"),
        "pressure_gradient": (c.pressure_gradient, "Pa/m"),
        "centroid_distance": (dist, "m"),
        "voxel_size": (np.asarray(up.voxel_size, dtype=float).reshape(3), "m"),
    }


def write_conductivity(
    path: str | os.PathLike,
    up: Upscaled,
    info: Mapping[int, SolveInfo],
    porosity: float,
    viscosity: float,
    box_length: float,
    inset: float,
    snapshot: Mapping[str, Any] | None = None,
    provenance_attrs: Mapping[str, Any] | None = None,
    porosity_rule_I: float = float("nan"),
    formula: str = "eq19",
    conventions: str = "as-printed",
    boundary: str = "staircase",
) -> Path:
    """Write ``K_{snap}.h5``.

    Parameters
    ----------
    up : Upscaled
        Result of :func:`flowup.upscale.upscale`.
    info : mapping of int to SolveInfo
        Per solved axis: convergence, residual, iterations, time.
    porosity : float
        Rule-I porosity of the trimmed sample.
    porosity_rule_I : float
        Porosity of the whole rule-I grid (before trimming).
    viscosity : float
        Pa s, of the solves.
    box_length : float
        Edge of the voxel box, m (the paper's ``L``; for the units conversion).
    inset : float
        ``p3`` used.
    snapshot : mapping, optional
        ``load_kpa``, ``branch``, ``removal_set``, ``snap``.
    formula : {"eq19", "hybge-flow3d"}
        ``upscale.formula`` that produced ``up`` (root attribute ``formula``).
    conventions : str
        Label of the conventions of the whole chain (``flowup.config.conventions_label``;
        root attribute ``conventions``).
    boundary : str
        ``flow.boundary`` of the solves (``staircase``, ``subvoxel`` or ``cutcell``; root
        attribute ``boundary``).
    """
    attrs: dict[str, Any] = dict(snapshot or {})
    attrs.update(
        axes="".join(AXIS_NAMES[a] for a in up.conductivity.axes),
        all_converged=bool(all(s.converged for s in info.values())),
        viscosity=float(viscosity),
        box_length=float(box_length),
        inset=float(inset),
        inset_box=[[int(s.start), int(s.stop)] for s in up.inset_box],
        sample_shape=[int(s) for s in up.sample_shape],
        asymmetry=float(up.conductivity.asymmetry),
        condition=float(up.conductivity.condition),
        formula=str(formula),
        conventions=str(conventions),
        boundary=str(boundary),
    )
    return write_artifact(
        path,
        conductivity_datasets(up, info, porosity, viscosity, box_length, porosity_rule_I,
                              formula=formula),
        attrs=attrs,
        provenance_attrs=provenance_attrs,
    )


def read_conductivity(path: str | os.PathLike):
    """Read ``K_{snap}.h5`` (a :class:`flowup.io.Artifact`; ``art["K"]`` etc.)."""
    return read_artifact(path)


# --- Richardson estimate (results/{case}/richardson/estimate.h5 + .csv) ---------------------
def richardson_entry(coarse, fine, order: float) -> dict[str, Any]:
    """Richardson estimate of one snapshot from its coarse and fine K artifacts.

    Parameters
    ----------
    coarse, fine : flowup.io.Artifact
        ``K_{snap}.h5`` of the same snapshot at two grids (read with
        :func:`read_conductivity`).
    order : float
        Assumed order of K in the voxel size.

    Returns
    -------
    dict
        ``ratio`` (from the voxel sizes), ``order``, the two porosities and voxel sizes,
        ``converged`` (both solves), and per quantity ``K`` / ``K_diag`` the
        :class:`~flowup.upscale.richardson.RichardsonEstimate` (SI units).
    """
    from flowup.upscale.richardson import richardson

    snap_c, snap_f = coarse.attrs.get("snap"), fine.attrs.get("snap")
    if snap_c != snap_f:
        raise ValueError(f"{coarse.path} (snap {snap_c}) and {fine.path} (snap {snap_f}) "
                         "are not the same snapshot")
    hc, hf = np.asarray(voxel_size_of(coarse)), np.asarray(voxel_size_of(fine))
    ratios = hc / hf
    # per-axis cells: every edge is refined by the same factor (grid_n cells per edge)
    if not np.all(ratios > 1) or np.ptp(ratios) > 1e-6 * ratios.mean():
        raise ValueError(f"{fine.path}: voxel size {hf.tolist()} m is not finer than "
                         f"{hc.tolist()} m of {coarse.path} by one factor on every axis")
    ratio = float(ratios.mean())
    h_c, h_f = float(hc.max()), float(hf.max())
    return {
        "snap": str(snap_c),
        "load_kpa": float(coarse.attrs.get("load_kpa", float("nan"))),
        "branch": str(coarse.attrs.get("branch", "")),
        "ratio": ratio,
        "order": float(order),
        "voxel_size": (h_c, h_f),
        "porosity": (float(coarse["porosity"]), float(fine["porosity"])),
        # estimated all the same, but flagged: an unconverged solve voids the estimate
        "converged": bool(coarse.attrs.get("all_converged", False))
        and bool(fine.attrs.get("all_converged", False)),
        "viscosity": float(fine.attrs["viscosity"]),
        "K": richardson(coarse["K"], fine["K"], ratio, order),
        "K_diag": richardson(coarse["K_diag"], fine["K_diag"], ratio, order),
    }


def richardson_table(entries: list[Mapping[str, Any]]):
    """One row per snapshot (pandas DataFrame): porosities, K_ii coarse / fine /
    extrapolated in the paper's units [cm^2/(Pa s)], relative error of the fine K_ii and
    its GCI [1]."""
    import pandas as pd

    rows = []
    for e in entries:
        est = e["K_diag"]
        row: dict[str, Any] = {
            "snap": e["snap"], "load_kpa": e["load_kpa"], "branch": e["branch"],
            "ratio": e["ratio"], "order": e["order"],
            "porosity_coarse": e["porosity"][0], "porosity_fine": e["porosity"][1],
        }
        paper = {q: to_paper_units(getattr(est, q), PAPER_BOX_LENGTH, e["viscosity"])
                 for q in ("coarse", "fine", "extrapolated")}
        for i in range(3):
            name = f"K{i + 1}{i + 1}"
            for q, values in paper.items():
                row[f"{name}_{q}"] = float(values[i])
            row[f"{name}_rel_error_fine"] = float(est.relative_error_fine[i])
            row[f"{name}_gci_fine"] = float(est.gci_fine[i])
        row["converged"] = e["converged"]
        rows.append(row)
    return pd.DataFrame(rows)


def write_richardson(path: str | os.PathLike, csv_path: str | os.PathLike,
                     entries: list[Mapping[str, Any]],
                     provenance_attrs: Mapping[str, Any] | None = None) -> Path:
    """Write the Richardson artifact and its table (:func:`richardson_table`, CSV), each
    atomically.

    HDF5 layout: per snapshot group ``{snap}/`` the coarse, fine and extrapolated ``K``
    (3, 3) and ``K_diag`` (3,) [m^2/(Pa s)], ``error_fine`` (same units),
    ``relative_error_fine`` and ``gci_fine`` [1], ``porosity`` and ``voxel_size`` (coarse,
    fine); group attributes ``load_kpa``, ``branch``, ``ratio``, ``order``, ``converged``.
    """
    table = richardson_table(list(entries))
    write_atomic(csv_path, lambda tmp: table.to_csv(tmp, index=False, float_format="%.10g"))
    datasets: dict[str, tuple[Any, str]] = {}
    groups: dict[str, dict[str, Any]] = {}
    for e in entries:
        g = e["snap"]
        for q in ("K", "K_diag"):
            est = e[q]
            datasets[f"{g}/{q}_coarse"] = (est.coarse, SI_UNITS)
            datasets[f"{g}/{q}_fine"] = (est.fine, SI_UNITS)
            datasets[f"{g}/{q}_extrapolated"] = (est.extrapolated, SI_UNITS)
            datasets[f"{g}/{q}_error_fine"] = (est.error_fine, SI_UNITS)
            datasets[f"{g}/{q}_relative_error_fine"] = (est.relative_error_fine, "1")
            datasets[f"{g}/{q}_gci_fine"] = (est.gci_fine, "1")
        datasets[f"{g}/porosity"] = (np.asarray(e["porosity"]), "1")
        datasets[f"{g}/voxel_size"] = (np.asarray(e["voxel_size"]), "m")
        groups[g] = {"load_kpa": e["load_kpa"], "branch": e["branch"], "ratio": e["ratio"],
                     "order": e["order"], "converged": e["converged"]}
    attrs = {"snapshots": [e["snap"] for e in entries],
             "all_converged": bool(all(e["converged"] for e in entries))}
    return write_artifact(path, datasets, attrs=attrs, provenance_attrs=provenance_attrs,
                          group_attrs=groups)


# --- conventions comparison (results/{case}/comparison/table.h5 + .csv) ---------------------
def comparison_table(arts: list):
    """One row per K artifact (pandas DataFrame), grouped by snapshot in the given order:
    ``snap``, ``load_kpa``, ``branch``, ``conventions``, ``grid_n``, ``voxel_size`` [m],
    ``porosity`` (trimmed sample), ``porosity_rule_I``, ``porosity_connected`` (mean over
    the solved axes, after connectivity and clean-up), ``porosity_domain`` (mean; the phi
    of the hybge-flow3d formula, NaN for eq19), ``K11``..``K33`` [cm^2/(Pa s)] (the paper's
    units) and ``K11_factor``.. = K_ii / K_ii of the snapshot's first row, ``converged``.
    """
    import pandas as pd

    rows: list[dict[str, Any]] = []
    first: dict[str, np.ndarray] = {}
    for art in arts:
        snap = str(art.attrs.get("snap", ""))
        mu = float(art.attrs["viscosity"])
        k = to_paper_units(np.asarray(art["K_diag"], dtype=float), PAPER_BOX_LENGTH, mu)
        ref = first.setdefault(snap, k)
        pdom = np.asarray(art.data.get("porosity_domain", np.full(3, np.nan)), dtype=float)
        pcon = np.asarray(art["porosity_connected"], dtype=float)
        row: dict[str, Any] = {
            "snap": snap,
            "load_kpa": float(art.attrs.get("load_kpa", float("nan"))),
            "branch": str(art.attrs.get("branch", "")),
            "conventions": str(art.attrs.get("conventions", "as-printed")),
            "grid_n": int(round(float(art.attrs["box_length"]) / max(voxel_size_of(art)))),
            "voxel_size": max(voxel_size_of(art)),
            "porosity": float(art["porosity"]),
            "porosity_rule_I": float(art.data.get("porosity_rule_I", float("nan"))),
            "porosity_connected": float(np.nanmean(pcon)) if np.isfinite(pcon).any()
            else float("nan"),
            "porosity_domain": float(np.nanmean(pdom)) if np.isfinite(pdom).any()
            else float("nan"),
        }
        for i in range(3):
            row[f"K{i + 1}{i + 1}"] = float(k[i])
        for i in range(3):
            row[f"K{i + 1}{i + 1}_factor"] = float(k[i] / ref[i])
        row["converged"] = bool(art.attrs.get("all_converged", False))
        rows.append(row)
    return pd.DataFrame(rows)


def write_comparison(path: str | os.PathLike, csv_path: str | os.PathLike, arts: list,
                     provenance_attrs: Mapping[str, Any] | None = None):
    """Write the comparison table (:func:`comparison_table`) as CSV and HDF5, each
    atomically; returns the table.

    HDF5 layout: per row ``{snap}/{conventions}/`` ``K_diag`` [m^2/(Pa s)], ``K_diag_paper``
    [cm^2/(Pa s)], ``factor`` [1] (against the snapshot's first convention), ``porosity``
    [1]; root attrs ``snapshots``, ``conventions``.
    """
    table = comparison_table(arts)
    write_atomic(csv_path, lambda tmp: table.to_csv(tmp, index=False, float_format="%.10g"))
    datasets: dict[str, tuple[Any, str]] = {}
    for art, (_, r) in zip(arts, table.iterrows(), strict=True):
        g = f"{r['snap']}/{r['conventions']}"
        datasets[f"{g}/K_diag"] = (np.asarray(art["K_diag"], dtype=float), SI_UNITS)
        datasets[f"{g}/K_diag_paper"] = (
            np.array([r["K11"], r["K22"], r["K33"]]), PAPER_UNITS)
        datasets[f"{g}/factor"] = (
            np.array([r["K11_factor"], r["K22_factor"], r["K33_factor"]]), "1")
        datasets[f"{g}/porosity"] = (float(r["porosity"]), "1")
    attrs = {"snapshots": sorted(set(table["snap"])) if len(table) else [],
             "conventions": list(dict.fromkeys(table["conventions"])) if len(table) else []}
    write_artifact(path, datasets, attrs=attrs, provenance_attrs=provenance_attrs)
    return table


_K_COLUMNS = tuple(f"K{i}{i}" for i in (1, 2, 3))


def read_richardson_table(path: str | os.PathLike):
    """Read the CSV of :func:`write_richardson` (the rows of :func:`richardson_table`).

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file when it is missing, unparsable or lacks a column of the writer.
    """
    required = ("snap", "load_kpa", "branch", "ratio", "order", "porosity_coarse",
                "porosity_fine", "converged") + tuple(
        f"{k}_{q}" for k in _K_COLUMNS
        for q in ("coarse", "fine", "extrapolated", "rel_error_fine", "gci_fine"))
    return read_csv_table(path, "Richardson", required, dtype={"snap": str})


def read_comparison_table(path: str | os.PathLike):
    """Read the CSV of :func:`write_comparison` (the rows of :func:`comparison_table`).

    Raises
    ------
    flowup.io.ArtifactError
        Naming the file when it is missing, unparsable or lacks a column of the writer.
    """
    required = ("snap", "load_kpa", "branch", "conventions", "grid_n", "voxel_size",
                "porosity", "porosity_rule_I", "porosity_connected", "porosity_domain",
                "converged") + _K_COLUMNS + tuple(f"{k}_factor" for k in _K_COLUMNS)
    return read_csv_table(path, "conventions comparison", required, dtype={"snap": str})
