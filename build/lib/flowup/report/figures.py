"""Figures of the report (paper Figs. 5, 7-17), drawn with matplotlib's object API.

Every function takes data already read (frames from :mod:`flowup.report.data`, arrays) plus
``out``, a path *without* suffix, and writes ``out.png`` and ``out.pdf``; it returns the
written paths.  No pyplot state is used (``matplotlib.figure.Figure`` + Agg), so the
functions are safe in scripts, tests and threads.

Conventions: K in the paper's units (Pa^-1 s^-1 cm^2, ``K_paper`` columns), loads in kPa,
porosity dimensionless; loading (L) filled markers, unloading (U) open markers; K11, K22,
K33 in the colours/markers of :data:`COMPONENT_STYLE`; the paper's data in grey, labelled
"paper".
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from flowup.biot.io import BiotProfiles
from flowup.fit.carman_kozeny import CKFit, PowerLawFit
from flowup.report.data import K_DIAG, KMEAN_PAPER, PAPER_SUFFIX

#: Component -> (colour, marker, label).
COMPONENT_STYLE = {
    "K11": ("tab:blue", "o", "$K_{11}$"),
    "K22": ("tab:orange", "s", "$K_{22}$"),
    "K33": ("tab:green", "^", "$K_{33}$"),
}
PAPER_COLOUR = "0.6"
#: Conductivities are drawn times this factor, like the paper's tables (K x 1e7).
K_SCALE = 1e7
K_LABEL = r"$K$ [10$^{-7}$ Pa$^{-1}$ s$^{-1}$ cm$^2$]"
KMEAN_LABEL = r"$\bar K = (K_{11}+K_{22}+K_{33})/3$ [10$^{-7}$ Pa$^{-1}$ s$^{-1}$ cm$^2$]"
LOAD_LABEL = "load [kPa]"
POROSITY_LABEL = r"porosity $\eta$ [-]"
#: Times of the Biot profiles (paper Fig. 16), s.
BIOT_TIMES = (0.2, 3.0, 5.0)
DPI = 150


def save(fig: Figure, out: str | os.PathLike) -> list[Path]:
    """Write ``out.png`` and ``out.pdf`` (parent created); return both paths."""
    base = Path(out)
    if base.suffix.lower() in (".png", ".pdf"):
        base = base.with_suffix("")
    base.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in (".png", ".pdf"):
        path = base.with_name(base.name + ext)
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
        paths.append(path)
    return paths


def _new(ncols: int = 1, nrows: int = 1, size: tuple[float, float] = (5.0, 3.8), **kw: Any):
    fig = Figure(figsize=(size[0] * ncols, size[1] * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _paper_col(k: str) -> str:
    return f"{k}{PAPER_SUFFIX}"


def _kscaled(df: pd.DataFrame | None) -> pd.DataFrame | None:
    """Copy with the paper-unit K columns multiplied by :data:`K_SCALE`."""
    if df is None:
        return None
    out = df.copy()
    for col in [*(_paper_col(k) for k in K_DIAG), KMEAN_PAPER]:
        if col in out.columns:
            out[col] = out[col] * K_SCALE
    return out


def _porosity_ticks(ax: Any) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(4))


def _branch_rows(df: pd.DataFrame, branch: str) -> pd.DataFrame:
    return df[df["branch"].astype(str) == branch]


def _ordered(df: pd.DataFrame) -> pd.DataFrame:
    """Rows in load-path order: loading by increasing load, then unloading decreasing."""
    if df.empty:
        return df
    lo = _branch_rows(df, "L").sort_values("load_kpa")
    un = _branch_rows(df, "U").sort_values("load_kpa", ascending=False)
    rest = df[~df["branch"].astype(str).isin(["L", "U"])]
    return pd.concat([lo, un, rest])


def _scatter_branches(
    ax: Any,
    df: pd.DataFrame,
    x: str,
    y: str,
    colour: str,
    marker: str,
    label: str | None,
    size: float = 36,
    path: bool = True,
    zorder: float = 3,
    alpha: float = 1.0,
) -> None:
    """Loading filled, unloading open markers, joined along the load path."""
    rows = _ordered(df.dropna(subset=[x, y]))
    if rows.empty:
        return
    if path:
        # one path per removal set: a derived case's sets are separate load paths
        groups = rows.groupby("removal_set") if "removal_set" in rows.columns else [(0, rows)]
        for _, grp in groups:
            ax.plot(grp[x], grp[y], "-", color=colour, lw=0.8, alpha=0.5 * alpha,
                    zorder=zorder - 1)
    for branch, face in (("L", colour), ("U", "white")):
        sel = _branch_rows(rows, branch)
        if sel.empty:
            continue
        ax.scatter(
            sel[x], sel[y], s=size, marker=marker, facecolors=face, edgecolors=colour,
            linewidths=1.0, zorder=zorder, alpha=alpha,
            label=None if label is None else (label if branch == "L" else None),
        )


def _branch_legend_handles(colour: str = "0.2") -> list[Any]:
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], ls="", marker="o", mfc=colour, mec=colour, label="loading (L)"),
        Line2D([], [], ls="", marker="o", mfc="white", mec=colour, label="unloading (U)"),
    ]


def _legend(ax: Any, extra: Sequence[Any] = (), **kw: Any) -> None:
    handles, labels = ax.get_legend_handles_labels()
    handles = list(handles) + list(extra)
    if handles:
        ax.legend(handles=handles, fontsize=7.5, framealpha=0.85, **kw)


def _paper_rows(paper: pd.DataFrame | None) -> pd.DataFrame | None:
    if paper is None or paper.empty:
        return None
    out = paper.copy()
    for k in K_DIAG:
        if _paper_col(k) not in out.columns and k in out.columns:
            out[_paper_col(k)] = out[k]
    if KMEAN_PAPER not in out.columns:
        out[KMEAN_PAPER] = out[[_paper_col(k) for k in K_DIAG]].mean(axis=1)
    return out


def _plain(df: pd.DataFrame) -> pd.DataFrame:
    """Snapshots without sphere removal (removal_set 0)."""
    if "removal_set" not in df.columns:
        return df
    return df[df["removal_set"] == 0]


def _title(ax: Any, text: str) -> None:
    ax.set_title(text, fontsize=10)


# --- per case (paper Figs. 8-11, 13, 14) ---------------------------------------------------
def plot_load_porosity(
    table: pd.DataFrame, case: str, out: str | os.PathLike, paper: pd.DataFrame | None = None
) -> list[Path]:
    """Load [kPa] vs porosity [-] of one case; removal sets as separate series."""
    fig, axes = _new()
    ax = axes[0, 0]
    pap = _paper_rows(paper)
    if pap is not None:
        for rs, grp in pap.groupby("removal_set"):
            _scatter_branches(ax, grp, "load_kpa", "porosity", PAPER_COLOUR, "D",
                              "paper" if rs == pap["removal_set"].min() else None, size=22,
                              zorder=2)
    sets = sorted(table["removal_set"].unique()) if "removal_set" in table else [0]
    for i, rs in enumerate(sets):
        grp = table[table["removal_set"] == rs] if "removal_set" in table else table
        label = "flowup" if rs == 0 else f"flowup, removal set {rs}"
        _scatter_branches(ax, grp, "load_kpa", "porosity", f"C{i if rs else 0}", "o", label)
    ax.set_xlabel(LOAD_LABEL)
    ax.set_ylabel(POROSITY_LABEL)
    _title(ax, f"({case}) load - porosity")
    _legend(ax, _branch_legend_handles())
    return save(fig, out)


def _components(ax: Any, table: pd.DataFrame, pap: pd.DataFrame | None, x: str,
                path: bool = True, size: float = 36, paper_size: float = 20) -> None:
    """K11, K22, K33 (``COMPONENT_STYLE``) against column ``x``: the paper's in grey
    behind, flowup's in colour."""
    if pap is not None and not pap.empty:
        for k, (_, marker, _label) in COMPONENT_STYLE.items():
            _scatter_branches(ax, pap, x, _paper_col(k), PAPER_COLOUR, marker,
                              "paper" if k == "K11" else None, size=paper_size, zorder=2,
                              path=path)
    for k, (colour, marker, label) in COMPONENT_STYLE.items():
        _scatter_branches(ax, table, x, _paper_col(k), colour, marker, label, size=size,
                          path=path)


def plot_load_K(
    table: pd.DataFrame, case: str, out: str | os.PathLike, paper: pd.DataFrame | None = None
) -> list[Path]:
    """Load [kPa] vs K11, K22, K33 [Pa^-1 s^-1 cm^2] of one case."""
    fig, axes = _new(size=(5.4, 3.9))
    ax = axes[0, 0]
    pap = _kscaled(_paper_rows(paper))
    table = _kscaled(table)
    plain = _plain(table)
    if plain.empty:
        plain = table
    pap_plain = None if pap is None else (_plain(pap) if not _plain(pap).empty else pap)
    _components(ax, plain, pap_plain, "load_kpa")
    ax.set_xlabel(LOAD_LABEL)
    ax.set_ylabel(K_LABEL)
    _title(ax, f"({case}) load - conductivity")
    _legend(ax, _branch_legend_handles(), ncols=2)
    return save(fig, out)


def plot_porosity_K(
    table: pd.DataFrame, case: str, out: str | os.PathLike, paper: pd.DataFrame | None = None
) -> list[Path]:
    """Porosity [-] vs K11, K22, K33 [Pa^-1 s^-1 cm^2] (the phase plane) of one case."""
    fig, axes = _new(size=(5.4, 3.9))
    ax = axes[0, 0]
    pap = _kscaled(_paper_rows(paper))
    table = _kscaled(table)
    _components(ax, table, pap, "porosity", path=False)
    ax.set_xlabel(POROSITY_LABEL)
    ax.set_ylabel(K_LABEL)
    _title(ax, f"({case}) porosity - conductivity")
    _legend(ax, _branch_legend_handles(), ncols=2)
    return save(fig, out)


# --- all cases (paper Fig. 7) --------------------------------------------------------------
def plot_overview(
    tables: Mapping[str, pd.DataFrame],
    out: str | os.PathLike,
    paper: Mapping[str, pd.DataFrame] | None = None,
) -> list[Path]:
    """Top row load vs K, bottom row porosity vs K; one column per case (shared K axis)."""
    cases = [c for c, t in tables.items() if not _plain(t).empty] or list(tables)
    n = max(len(cases), 1)
    fig, axes = _new(ncols=n, nrows=2, size=(3.3, 3.0), sharey=True)
    for j, case in enumerate(cases):
        table = _kscaled(_plain(tables[case]))
        pap = _kscaled(_paper_rows((paper or {}).get(case)))
        pap = None if pap is None else _plain(pap)
        for row, x in ((0, "load_kpa"), (1, "porosity")):
            ax = axes[row, j]
            _components(ax, table, pap, x, path=row == 0, size=18, paper_size=12)
            ax.set_xlabel(LOAD_LABEL if row == 0 else POROSITY_LABEL)
            ax.tick_params(labelsize=8)
            if row == 1:
                _porosity_ticks(ax)
            if j == 0:
                ax.set_ylabel(K_LABEL)
            if row == 0:
                _title(ax, f"({case})")
    if cases:
        _legend(axes[0, 0], _branch_legend_handles(), loc="best")
    fig.suptitle("Load - porosity - conductivity, all cases (grey: paper)", fontsize=11)
    return save(fig, out)


# --- sphere removal (paper Fig. 12) --------------------------------------------------------
def plot_removal(
    table: pd.DataFrame,
    parent_table: pd.DataFrame | None,
    case: str,
    parent: str,
    out: str | os.PathLike,
    paper: pd.DataFrame | None = None,
    paper_parent: pd.DataFrame | None = None,
) -> list[Path]:
    """Porosity vs mean K of the removal sets (one colour per load), with the parent's
    snapshots they were made from; bars span min..max of K11, K22, K33."""
    fig, axes = _new(size=(5.6, 4.0))
    ax = axes[0, 0]
    loads = sorted(table["load_kpa"].unique())
    table = _kscaled(table)
    parent_table = _kscaled(parent_table)
    pap = _kscaled(_paper_rows(paper))
    papp = _kscaled(_paper_rows(paper_parent))
    if pap is not None:
        ax.scatter(pap["porosity"], pap[KMEAN_PAPER], s=22, marker="D", color=PAPER_COLOUR,
                   label=f"paper ({case})", zorder=2)
    if papp is not None:
        sel = papp[(papp["branch"] == "L") & papp["load_kpa"].isin(loads)]
        ax.scatter(sel["porosity"], sel[KMEAN_PAPER], s=50, marker="*", color=PAPER_COLOUR,
                   label=f"paper ({parent})", zorder=2)
    comps = [_paper_col(k) for k in K_DIAG]
    for i, load in enumerate(loads):
        colour = f"C{i}"
        grp = table[table["load_kpa"] == load].sort_values("porosity")
        kmin, kmax = grp[comps].min(axis=1), grp[comps].max(axis=1)
        ax.errorbar(grp["porosity"], grp[KMEAN_PAPER],
                    yerr=[grp[KMEAN_PAPER] - kmin, kmax - grp[KMEAN_PAPER]], fmt="o-",
                    color=colour, ms=5, lw=1, capsize=2, label=f"({case}) {load:g} kPa", zorder=3)
        if parent_table is not None:
            par = _plain(parent_table)
            par = par[(par["branch"] == "L") & (par["load_kpa"] == load)]
            if not par.empty:
                ax.scatter(par["porosity"], par[KMEAN_PAPER], s=90, marker="*", color=colour,
                           edgecolors="k", linewidths=0.6, zorder=4,
                           label=f"({parent}) {load:g} kPa")
    for _, row in table.iterrows():
        ax.annotate(f"{int(row['removal_set'])}", (row["porosity"], row[KMEAN_PAPER]),
                    textcoords="offset points", xytext=(4, -9), fontsize=6.5, color="0.3")
    ax.set_xlabel(POROSITY_LABEL)
    ax.set_ylabel(KMEAN_LABEL)
    _title(ax, f"({case}): spheres removed from ({parent}); numbers = removal set")
    _legend(ax, loc="upper left")
    return save(fig, out)


# --- Carman-Kozeny fits (paper Fig. 15, Table 2) -------------------------------------------
def _ck_panel(
    ax: Any,
    eta: np.ndarray,
    kmean: np.ndarray,
    comps: np.ndarray,
    law: Any,
    grid: np.ndarray,
    band: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    paper_law: Any,
    title: str,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
) -> None:
    for i, k in enumerate(K_DIAG):
        colour, marker, label = COMPONENT_STYLE[k]
        ax.scatter(eta, comps[:, i], s=12, marker=marker, facecolors="none", edgecolors=colour,
                   alpha=0.6, label=label, zorder=2)
    ax.scatter(eta, kmean, s=22, color="k", label=r"$\bar K$ (fitted data)", zorder=3)
    if extra is not None and extra[0].size:
        ax.scatter(extra[0], extra[1], s=60, marker="*", color="k", label="parent snapshots",
                   zorder=3)
    if band is not None and np.all(np.isfinite(band[1])):
        ax.fill_between(grid, band[1], band[2], color="tab:red", alpha=0.18, lw=0,
                        label="95 % confidence band")
    if law is not None:
        ax.plot(grid, law(grid) * K_SCALE, "-", color="tab:red", lw=1.6, label="flowup fit")
    if paper_law is not None:
        ax.plot(grid, paper_law(grid) * K_SCALE, "--", color=PAPER_COLOUR, lw=1.4,
                label="paper (Table 2)")
    ax.set_xlabel(POROSITY_LABEL)
    ax.set_ylabel(KMEAN_LABEL)
    _title(ax, title)
    _legend(ax, loc="upper left")


def _power_law(prefactor: float, exponent: float, eta_scale: float = 1.0) -> Any:
    """``eta -> prefactor (eta / eta_scale)^exponent`` (the paper's Table-2 laws)."""
    return lambda eta: prefactor * (np.asarray(eta, dtype=float) / eta_scale) ** exponent


def _band(law: PowerLawFit, grid: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The fit stage's band of the mean, scaled like the plotted K (None without dof)."""
    if law.dof < 1:
        return None
    return tuple(b * K_SCALE for b in law.mean_band(grid))


def plot_ck_fit(
    table: pd.DataFrame,
    fit: CKFit,
    case: str,
    out: str | os.PathLike,
    paper_fit: Mapping[str, float] | None = None,
    extra_points: pd.DataFrame | None = None,
) -> list[Path]:
    """Raw ``K = C1 eta^a1`` (left) and normalized ``K = C2 (eta/eta0)^a2`` (right) fits
    with the fitted data, a 95 % confidence band and the paper's Table-2 curve.

    Parameters
    ----------
    table : DataFrame
        The case's report table; converged rows with finite, positive K are the data.
    fit : CKFit
        From :func:`flowup.report.data.read_case_fit` (prefactors in the paper's units).
    paper_fit : mapping, optional
        ``C1, alpha1, C2, alpha2, eta0`` of the paper (Table 2), Pa^-1 s^-1 cm^2.
    extra_points : DataFrame, optional
        Further rows fitted together with the case (e.g. the parent's snapshots of D.r).

    Notes
    -----
    The band is the fit stage's t-band of the mean of each log-log least-squares fit
    (:meth:`flowup.fit.carman_kozeny.PowerLawFit.mean_band`, from the statistics written
    to ``ck_fit.json``); for the anchored normalized fit it is the band of the
    one-parameter fit through ``(eta0, K0)``, of zero width at ``eta0``.
    """
    comps_cols = [_paper_col(k) for k in K_DIAG]
    data = table[table["converged"].astype(bool)].dropna(subset=["porosity", *comps_cols])
    data = data[(data[comps_cols] > 0).all(axis=1)]
    eta = data["porosity"].to_numpy(float)
    comps = data[comps_cols].to_numpy(float) * K_SCALE
    kmean = comps.mean(axis=1)
    ex_eta = np.empty(0)
    ex_k = np.empty(0)
    if extra_points is not None and not extra_points.empty:
        ex = extra_points.dropna(subset=["porosity", KMEAN_PAPER])
        ex_eta = ex["porosity"].to_numpy(float)
        ex_k = ex[KMEAN_PAPER].to_numpy(float) * K_SCALE
    all_eta = np.concatenate([eta, ex_eta])
    lo, hi = (all_eta.min(), all_eta.max()) if all_eta.size else (0.35, 0.4)
    pad = 0.08 * (hi - lo if hi > lo else 0.01)
    grid = np.linspace(lo - pad, hi + pad, 200)
    fig, axes = _new(ncols=2, size=(5.0, 3.9))
    pf = dict(paper_fit) if paper_fit else None
    paper_raw = _power_law(pf["C1"], pf["alpha1"]) if pf else None
    paper_norm = _power_law(pf["C2"], pf["alpha2"], pf["eta0"]) if pf else None
    raw = fit.raw
    band_raw = _band(raw, grid)
    r2 = f", $R^2$ = {raw.r2:.3f}" if np.isfinite(raw.r2) else ""
    title_raw = (
        f"({case}) $K = C_1\\eta^{{\\alpha_1}}$: $C_1$ = {raw.prefactor:.3g} "
        "Pa$^{-1}$ s$^{-1}$ cm$^2$, "
        f"$\\alpha_1$ = {raw.exponent:.2f}{r2}"
    )
    extra = (ex_eta, ex_k) if ex_eta.size else None
    _ck_panel(axes[0, 0], eta, kmean, comps, raw, grid, band_raw, paper_raw, title_raw, extra)
    norm = fit.normalized
    band_norm = None
    if norm is not None:
        band_norm = _band(norm, grid)
        title_norm = (
            f"({case}) $K = C_2(\\eta/\\eta_0)^{{\\alpha_2}}$: $C_2$ = {norm.prefactor:.3g}, "
            f"$\\alpha_2$ = {norm.exponent:.2f}, $\\eta_0$ = {norm.eta_scale:.4f}"
        )
    else:
        title_norm = f"({case}) normalized fit: none"
    _ck_panel(axes[0, 1], eta, kmean, comps, norm, grid, band_norm, paper_norm, title_norm,
              extra)
    for ax in axes[0]:
        ax.title.set_fontsize(8.5)
    return save(fig, out)


# --- Biot (paper Figs. 16, 17; Table 4 variants) -------------------------------------------
def _biot_scaled(prof: BiotProfiles, var: str) -> tuple[np.ndarray | None, str]:
    """Values for plotting with their axis label (m -> mm, Pa -> kPa)."""
    unit = prof.units.get(var, "")
    if var == "u":
        if unit in ("m", ""):
            return prof.u * 1e3, "displacement $u$ [mm]"
        return prof.u, f"displacement $u$ [{unit}]"
    if var == "p":
        if unit in ("Pa", ""):
            return prof.p * 1e-3, "pressure $p$ [kPa]"
        return prof.p, f"pressure $p$ [{unit}]"
    if var == "eta":
        return prof.eta, r"porosity $\eta$ [-]"
    unit = (unit or "m^2").replace("^2", "$^2$")
    return prof.kappa, rf"permeability $\kappa$ [{unit}]"


_BIOT_VARS = ("u", "p", "eta", "kappa")


def _biot_x(prof: BiotProfiles, var: str) -> np.ndarray:
    return prof.x_nodes if var == "u" else prof.x_cells


def _x_label(prof: BiotProfiles) -> str:
    unit = prof.units.get("x_nodes") or prof.units.get("x_cells") or "m"
    return f"$x$ [{unit}]"


def plot_biot_profiles(
    prof: BiotProfiles,
    study: str,
    out: str | os.PathLike,
    times: Sequence[float] = BIOT_TIMES,
) -> list[Path]:
    """u, p, eta, kappa against x at the stored times nearest ``times`` (s) (Fig. 16)."""
    fig, axes = _new(ncols=2, nrows=2, size=(4.4, 3.0))
    idx = []
    for t in times:
        i = prof.index_at(t)
        if i not in idx:
            idx.append(i)
    for ax, var in zip(axes.ravel(), _BIOT_VARS, strict=True):
        vals, label = _biot_scaled(prof, var)
        if vals is None:
            ax.text(0.5, 0.5, f"no {var} in the file", ha="center", va="center",
                    transform=ax.transAxes)
        else:
            for j, i in enumerate(idx):
                ax.plot(_biot_x(prof, var), vals[i], color=f"C{j}", lw=1.4,
                        label=f"t = {prof.times[i]:.3g} s")
            ax.legend(fontsize=7.5)
        ax.set_xlabel(_x_label(prof))
        ax.set_ylabel(label)
    fig.suptitle(f"Biot {study}: profiles at t = " + ", ".join(f"{t:g}" for t in times) + " s",
                 fontsize=10)
    return save(fig, out)


def plot_biot_compare(
    profiles: Mapping[str, BiotProfiles],
    out: str | os.PathLike,
    t: float = 3.0,
    title: str = "",
) -> list[Path]:
    """u, p, eta, kappa at time ``t`` (s) for several studies, one line each (Fig. 17)."""
    fig, axes = _new(ncols=2, nrows=2, size=(4.4, 3.0))
    first = next(iter(profiles.values()), None)
    styles = ("-", "--", "-.", ":")
    for ax, var in zip(axes.ravel(), _BIOT_VARS, strict=True):
        label = var
        for j, (name, prof) in enumerate(profiles.items()):
            vals, label = _biot_scaled(prof, var)
            if vals is None:
                continue
            i = prof.index_at(t)
            ax.plot(_biot_x(prof, var), vals[i], styles[j % 4], color=f"C{j}", lw=1.4,
                    label=f"{name} (t = {prof.times[i]:.3g} s)")
        ax.set_ylabel(label)
        ax.set_xlabel(_x_label(first) if first is not None else "$x$ [m]")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.suptitle(title or f"Biot studies at t = {t:g} s", fontsize=10)
    return save(fig, out)


# --- geometry (paper Fig. 5 in spirit) -----------------------------------------------------
_AXES = ("x", "y", "z")


def velocity_slice(
    fluid: np.ndarray,
    speed: np.ndarray,
    axis: int,
    index: int | None = None,
) -> tuple[np.ndarray, int, int, int]:
    """A plane containing the flow ``axis``: returns (masked |u| image (rows = second
    in-plane axis), normal axis, first in-plane axis, plane index)."""
    normal = (axis + 2) % 3
    inplane = sorted({0, 1, 2} - {normal})
    idx = fluid.shape[normal] // 2 if index is None else int(index)
    sl: list[Any] = [slice(None)] * 3
    sl[normal] = idx
    img = np.ma.masked_where(~fluid[tuple(sl)], speed[tuple(sl)])
    # imshow rows are the vertical axis: put the second in-plane axis vertical
    return img.T, normal, inplane[0], idx


def plot_flow_slices(
    slices: Sequence[Mapping[str, Any]],
    out: str | os.PathLike,
    title: str = "",
) -> list[Path]:
    """Velocity magnitude on a mid-plane through the flow direction, solid in grey.

    Parameters
    ----------
    slices : sequence of mapping
        One panel each, keys ``fluid`` (bool (nx, ny, nz)), ``speed`` (|u| at cell centres,
        m/s, same shape), ``axis`` (0/1/2, flow direction), ``voxel_size`` (m),
        ``label`` (str); optional ``origin`` (3,) m. Or one plane: 2-D ``fluid`` and
        ``speed`` with ``normal`` (its normal axis) and ``index`` (its cell index).
    """
    n = max(len(slices), 1)
    fig, axes = _new(ncols=n, size=(4.3, 4.0))
    vmax = max((float(np.nanmax(np.where(s["fluid"], s["speed"], np.nan))) for s in slices
                if np.any(s["fluid"])), default=1.0)
    im = None
    for ax, s in zip(axes[0], slices, strict=False):
        fluid = np.asarray(s["fluid"], dtype=bool)
        if fluid.ndim == 2:  # one plane already (a Stokes summary's mid-plane)
            normal, idx = int(s["normal"]), int(s["index"])
            first = min({0, 1, 2} - {normal})
            img = np.ma.masked_where(~fluid, np.asarray(s["speed"])).T
        else:
            img, normal, first, idx = velocity_slice(fluid, np.asarray(s["speed"]),
                                                     int(s["axis"]))
        hv = np.broadcast_to(np.asarray(s["voxel_size"], dtype=float), (3,)) * 1e3
        origin = np.asarray(s.get("origin", (0.0, 0.0, 0.0)), dtype=float) * 1e3
        second = ({0, 1, 2} - {normal, first}).pop()
        extent = (origin[first], origin[first] + img.shape[1] * hv[first],
                  origin[second], origin[second] + img.shape[0] * hv[second])
        ax.set_facecolor("0.55")
        im = ax.imshow(img, origin="lower", extent=extent, cmap="viridis", vmin=0.0, vmax=vmax,
                       interpolation="nearest")
        ax.set_xlabel(f"{_AXES[first]} [mm]")
        ax.set_ylabel(f"{_AXES[second]} [mm]")
        ax.set_title(f"{s.get('label', '')}\nplane {_AXES[normal]} = "
                     f"{origin[normal] + (idx + 0.5) * hv[normal]:.2f} mm, flow along "
                     f"{_AXES[int(s['axis'])]}", fontsize=9)
        ax.set_aspect("equal")
    if im is not None:
        fig.colorbar(im, ax=list(axes[0]), label="$|U|$ [m/s] (grey: solid)", shrink=0.85)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, out)


def sphere_sections(
    positions: np.ndarray, radii: np.ndarray, normal: int, coord: float
) -> tuple[np.ndarray, np.ndarray]:
    """Circles where the plane ``x_normal = coord`` (m) cuts the spheres: (centres (k, 2)
    in the two remaining axes, radii (k,)), m."""
    pos = np.asarray(positions, dtype=float)
    rad = np.asarray(radii, dtype=float)
    d = pos[:, normal] - coord
    hit = np.abs(d) < rad
    keep = [a for a in range(3) if a != normal]
    return pos[hit][:, keep], np.sqrt(rad[hit] ** 2 - d[hit] ** 2)


def plot_assembly(
    positions: np.ndarray,
    radii: np.ndarray,
    box_lo: np.ndarray,
    box_hi: np.ndarray,
    out: str | os.PathLike,
    title: str = "",
    normals: Sequence[int] = (2, 1),
) -> list[Path]:
    """Sections of the sphere assembly by mid-planes (default z = mid: x-y view, and
    y = mid: x-z view with the load axis z vertical); lengths in mm."""
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    fig, axes = _new(ncols=len(normals), size=(4.0, 4.0))
    for ax, normal in zip(axes[0], normals, strict=True):
        coord = 0.5 * (lo[normal] + hi[normal])
        centres, rr = sphere_sections(positions, radii, normal, coord)
        keep = [a for a in range(3) if a != normal]
        patches = [Circle((c[0] * 1e3, c[1] * 1e3), r * 1e3) for c, r in zip(centres, rr,
                                                                             strict=True)]
        ax.add_collection(PatchCollection(patches, facecolor="#d8b27a", edgecolor="#5a4220",
                                          linewidth=0.4))
        ax.add_patch(Rectangle((lo[keep[0]] * 1e3, lo[keep[1]] * 1e3),
                               (hi[keep[0]] - lo[keep[0]]) * 1e3,
                               (hi[keep[1]] - lo[keep[1]]) * 1e3, fill=False, ec="k", lw=1.0))
        m = 0.03 * (hi - lo).max() * 1e3
        ax.set_xlim(lo[keep[0]] * 1e3 - m, hi[keep[0]] * 1e3 + m)
        ax.set_ylim(lo[keep[1]] * 1e3 - m, hi[keep[1]] * 1e3 + m)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{_AXES[keep[0]]} [mm]")
        ax.set_ylabel(f"{_AXES[keep[1]]} [mm]")
        ax.set_title(f"section {_AXES[normal]} = {coord * 1e3:.2f} mm ({len(rr)} spheres cut)",
                     fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, out)
