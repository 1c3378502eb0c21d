"""``results/summary.md`` (and ``summary.html`` for the Snakemake report).

The summary is built as a small document model (:class:`Document`: headings, paragraphs,
lists, tables) from data already read, then rendered to Markdown and HTML, so both carry
the same content.  Comparison columns are in the paper's units (Pa^-1 s^-1 cm^2, L = 1 cm,
mu = 1 Pa s); every table header names its unit.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flowup.biot.io import BiotMetrics
from flowup.fit.carman_kozeny import CKFit
from flowup.report.data import K_DIAG, KMEAN_PAPER, PAPER_SUFFIX
from flowup.report.paper import LAMBDA0, PAPER_NOTES, PaperReference, shipped_reference_dir

KU = "Pa⁻¹ s⁻¹ cm²"
DASH = "—"


# --- document model ------------------------------------------------------------------------
@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""


@dataclass
class Document:
    """Blocks rendered to Markdown (:meth:`to_markdown`) or HTML (:meth:`to_html`)."""

    title: str
    blocks: list[Any] = field(default_factory=list)

    def add(self, block: Any) -> None:
        self.blocks.append(block)

    def tables(self) -> list[Table]:
        return [b for b in self.blocks if isinstance(b, Table)]

    def to_markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if isinstance(b, Heading):
                out += [f"{'#' * (b.level + 1)} {b.text}", ""]
            elif isinstance(b, Para):
                out += [b.text, ""]
            elif isinstance(b, Bullets):
                out += [f"- {item}" for item in b.items] + [""]
            elif isinstance(b, Table):
                if b.caption:
                    out += [f"*{b.caption}*", ""]
                esc = [[c.replace("|", "\\|") for c in r] for r in (b.columns, *b.rows)]
                out.append("| " + " | ".join(esc[0]) + " |")
                out.append("|" + "|".join("---" for _ in b.columns) + "|")
                out += ["| " + " | ".join(r) + " |" for r in esc[1:]]
                out.append("")
        return "\n".join(out).rstrip() + "\n"

    def to_html(self) -> str:
        e = html.escape
        body = [f"<h1>{e(self.title)}</h1>"]
        for b in self.blocks:
            if isinstance(b, Heading):
                body.append(f"<h{b.level + 1}>{e(b.text)}</h{b.level + 1}>")
            elif isinstance(b, Para):
                body.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, Bullets):
                body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
            elif isinstance(b, Table):
                cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
                head = "".join(f"<th>{e(c)}</th>" for c in b.columns)
                rows = "".join(
                    "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b.rows
                )
                body.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{rows}</tbody>"
                            "</table>")
        style = (
            "body{font-family:sans-serif;max-width:75em;margin:1em auto;padding:0 1em}"
            "table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.85em}"
            "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}"
            "th{background:#eee}caption{text-align:left;font-style:italic;padding:2px}"
        )
        return (
            "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
            f"<title>{e(self.title)}</title><style>{style}</style></head><body>\n"
            + "\n".join(body)
            + "\n</body></html>\n"
        )


def _inline(text: str) -> str:
    """Escape, then render `code` spans."""
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


# --- number formatting ---------------------------------------------------------------------
def fmt(v: Any, digits: int = 3, kind: str = "g") -> str:
    """Number -> text; NaN/None -> an em dash."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return DASH if v is None else str(v)
    if not math.isfinite(x):
        return DASH
    if kind == "f":
        return f"{x:.{digits}f}"
    return f"{x:.{digits}g}"


def interval(ci: tuple[float, float], digits: int = 3) -> str:
    """A confidence interval as ``[lo, hi]`` (unambiguous with negative bounds)."""
    return f"[{fmt(ci[0], digits)}, {fmt(ci[1], digits)}]"


def ratio(a: Any, b: Any) -> float:
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return float("nan")
    return a / b if b not in (0.0,) and math.isfinite(a) and math.isfinite(b) else float("nan")


# --- sections ------------------------------------------------------------------------------
def _path_order(df: pd.DataFrame) -> pd.DataFrame:
    key = np.where(df["branch"].astype(str) == "U", 2e6 - df["load_kpa"], df["load_kpa"])
    return df.assign(_o=key).sort_values(["removal_set", "_o"] if "removal_set" in df else "_o"
                                         ).drop(columns="_o")


def case_comparison(table: pd.DataFrame | None, paper_rows: pd.DataFrame) -> Table:
    """Porosity and K11..K33 of a case beside the paper's, with ratios flowup/paper."""
    derived = table is not None and (table["removal_set"] > 0).any()
    derived = derived or (not paper_rows.empty and (paper_rows["removal_set"] > 0).any())
    keys = ["load_kpa", "branch", "removal_set"]
    ours = pd.DataFrame(columns=keys) if table is None else table.copy()
    pap = paper_rows.rename(columns={"porosity": "porosity_ref",
                                     **{k: f"{k}_ref" for k in K_DIAG}})
    if pap.empty:
        merged = ours.copy()
        for c in ["porosity_ref", *[f"{k}_ref" for k in K_DIAG]]:
            merged[c] = np.nan
    else:
        pap = pap[[*keys, "porosity_ref", *[f"{k}_ref" for k in K_DIAG]]]
        merged = ours.merge(pap, on=keys, how="outer")
    merged = _path_order(merged) if not merged.empty else merged
    cols = ["load [kPa]", "branch"] + (["removal set"] if derived else [])
    whole = "porosity_rule_I" in merged.columns and merged["porosity_rule_I"].notna().any()
    cols += ["converged", "η flowup [-]", "η paper [-]", "η ratio"]
    if whole:
        cols += ["η whole grid [-]", "η whole ratio"]
    for k in K_DIAG:
        cols += [f"{k} flowup [1e-7 {KU}]", f"{k} paper [1e-7 {KU}]", f"{k} ratio"]
    rows = []
    for _, r in merged.iterrows():
        conv = r.get("converged")
        conv_s = DASH if conv is None or (isinstance(conv, float) and math.isnan(conv)) else (
            "yes" if bool(conv) else "NO")
        row = [fmt(r["load_kpa"], 4), str(r["branch"])]
        if derived:
            row.append(str(int(r["removal_set"])))
        row += [conv_s, fmt(r.get("porosity"), 6, "f"), fmt(r.get("porosity_ref"), 6, "f"),
                fmt(ratio(r.get("porosity"), r.get("porosity_ref")), 4, "f")]
        if whole:
            row += [fmt(r.get("porosity_rule_I"), 6, "f"),
                    fmt(ratio(r.get("porosity_rule_I"), r.get("porosity_ref")), 4, "f")]
        for k in K_DIAG:
            mine = r.get(f"{k}{PAPER_SUFFIX}")
            ref = r.get(f"{k}_ref")
            row += [fmt(float(mine) * 1e7 if mine is not None else np.nan, 3),
                    fmt(float(ref) * 1e7 if ref is not None else np.nan, 3),
                    fmt(ratio(mine, ref), 3, "f")]
        rows.append(tuple(row))
    return Table(tuple(cols), tuple(rows))


def _ratio_summary(table: pd.DataFrame | None, paper_rows: pd.DataFrame) -> str:
    if table is None or paper_rows.empty:
        return ""
    keys = ["load_kpa", "branch", "removal_set"]
    m = table.merge(paper_rows, on=keys, suffixes=("", "_ref"))
    if m.empty:
        return "No snapshot matches the paper's loads/branches."
    kr = np.concatenate([(m[f"{k}{PAPER_SUFFIX}"] / m[f"{k}_ref"]).to_numpy() for k in K_DIAG])
    pr = (m["porosity"] / m["porosity_ref"]).to_numpy()
    kr, pr = kr[np.isfinite(kr)], pr[np.isfinite(pr)]
    if not kr.size:
        return f"{len(m)} snapshots match the paper; no conductivities to compare yet."
    whole = ""
    if "porosity_rule_I" in m.columns:
        wr = (m["porosity_rule_I"] / m["porosity_ref"]).to_numpy()
        wr = wr[np.isfinite(wr)]
        if wr.size:
            whole = (f" (whole grid before trimming: {fmt(np.median(wr), 4, 'f')}, range "
                     f"{fmt(wr.min(), 4, 'f')}-{fmt(wr.max(), 4, 'f')})")
    conv = ""
    if "conventions" in table.columns:
        names = sorted({str(c) for c in table["conventions"].dropna()})
        conv = f" K conventions: {', '.join(names)} (docs/upscale.md)." if names else ""
    if "boundary" in table.columns:
        names = sorted({str(c) for c in table["boundary"].dropna()})
        conv += f" Flow boundary: {', '.join(names)} (docs/flow.md)." if names else ""
    return (
        f"{len(m)} snapshots match the paper; porosity ratio flowup/paper "
        f"{fmt(np.median(pr), 4, 'f')} (median, range {fmt(pr.min(), 4, 'f')}-"
        f"{fmt(pr.max(), 4, 'f')}){whole}; K ratio {fmt(np.median(kr), 3, 'f')} (median, "
        f"range {fmt(kr.min(), 3, 'f')}-{fmt(kr.max(), 3, 'f')})." + conv
    )


def ck_comparison(fits: Mapping[str, CKFit], paper: pd.DataFrame,
                  mean_of: Mapping[str, Sequence[str]] | None = None) -> Table:
    """Table 2 beside flowup's fits (C in the paper's units).

    ``mean_of``: case -> the diagonal entries its mean fit averages, for the cases that
    solved only some axes (:attr:`flowup.fit.CKFitSet.mean_of`); such a case is labelled
    with them, since the paper's fit is the mean of all three.
    """
    partial = {c: tuple(m) for c, m in (mean_of or {}).items() if len(m) < 3}
    cols = (
        "case",
        f"C1 flowup [1e-3 {KU}]", f"C1 paper [1e-3 {KU}]", "C1 ratio",
        "α1 flowup [-]", "α1 95 % CI [-]", "α1 paper [-]", "α1 diff [-]",
        f"C2 flowup [1e-7 {KU}]", f"C2 paper [1e-7 {KU}]", "C2 ratio",
        "α2 flowup [-]", "α2 paper [-]", "α2 diff [-]",
        "η0 flowup [-]", "η0 paper [-]", "R² (raw, ln K) [-]", "n points",
    )
    rows = []
    for case, fit in fits.items():
        ref = paper.loc[case] if (not paper.empty and case in paper.index) else None

        def rv(key: str, ref: Any = ref) -> float:
            return float(ref[key]) if ref is not None else float("nan")

        c1, a1, c2, a2, e0 = fit.C1, fit.alpha1, fit.C2, fit.alpha2, fit.eta0
        r2, ci, n = fit.raw.r2, interval(fit.raw.exponent_ci), str(fit.raw.n)
        rows.append((
            f"{case} (mean of {', '.join(partial[case])})" if case in partial else case,
            fmt(c1 * 1e3, 4), fmt(rv("C1") * 1e3, 4), fmt(ratio(c1, rv("C1")), 3, "f"),
            fmt(a1, 3), ci, fmt(rv("alpha1"), 3), fmt(a1 - rv("alpha1"), 2, "f"),
            fmt(c2 * 1e7, 3), fmt(rv("C2") * 1e7, 3), fmt(ratio(c2, rv("C2")), 3, "f"),
            fmt(a2, 3), fmt(rv("alpha2"), 3), fmt(a2 - rv("alpha2"), 2, "f"),
            fmt(e0, 6, "f"), fmt(rv("eta0"), 6, "f"), fmt(r2, 3, "f"), n,
        ))
    note = (" Cases labelled \"mean of ...\" solved only those axes (flow.axes): their fit "
            "is of the mean of the solved entries, not of all three." if partial else "")
    return Table(cols, tuple(rows),
                 "Table 2: K = C1 η^α1 and K = C2 (η/η0)^α2 (mean of the diagonal)." + note)


_BIOT_COLS = (("u_inf_mm", "‖u(·,3)‖∞ [mm]", 6), ("p_inf_kpa", "‖p(·,3)‖∞ [kPa]", 6),
              ("eta_min", "η_min(t=3) [-]", 6), ("eta_max", "η_max(t=3) [-]", 6))


def _metric(m: BiotMetrics, key: str) -> float:
    return float(getattr(m, key))


def _study_keys(m: BiotMetrics) -> tuple[float, float]:
    """(Carman-Kozeny exponent, lambda [Pa]) of a study; a permeability that is not a
    Carman-Kozeny law (no exponent) does not change with porosity: alpha_CK = 0."""
    return (m.alpha_ck if math.isfinite(m.alpha_ck) else 0.0), m.lambda_Pa


def biot_comparison(
    metrics: Mapping[str, BiotMetrics], paper: PaperReference
) -> tuple[Table, Table]:
    """Tables 3 and 4 beside flowup's Biot examples.

    Rows are matched by content: a study with lambda0 and exponent 0/5/7 is a Table-3 row;
    one with exponent 7 and the lambda of a Table-4 row is that row (several studies may
    share one, e.g. the same stiffness from two initial porosities).
    """
    t3 = paper.biot3.set_index("alpha_CK") if not paper.biot3.empty else pd.DataFrame()
    t4 = paper.biot4
    cols3 = ["study", "α_CK [-]"]
    for _, label, _ in (*_BIOT_COLS, ("T_eq", "T_eq [s]", 4)):
        cols3 += [f"{label} flowup", f"{label} paper", "ratio"]
    cols4 = ["study", "λ [1e7 Pa]", "μ [1e7 Pa]"]
    for _, label, _ in _BIOT_COLS:
        cols4 += [f"{label} flowup", f"{label} paper", "ratio"]
    rows3, rows4 = [], []
    for study, m in metrics.items():
        alpha, lam = _study_keys(m)
        if math.isfinite(lam) and np.isclose(lam, LAMBDA0, rtol=1e-3):
            ref = t3.loc[alpha] if (not t3.empty and alpha in t3.index) else None
            row = [study, fmt(alpha, 2)]
            for k, _, d in (*_BIOT_COLS, ("T_eq", "", 4)):
                r = float(ref[k]) if ref is not None else float("nan")
                row += [fmt(_metric(m, k), d), fmt(r, d), fmt(ratio(_metric(m, k), r), 4, "f")]
            rows3.append(tuple(row))
        if alpha != 7.0 or not math.isfinite(lam):
            continue
        ref = None
        if not t4.empty:
            hit = t4[np.isclose(t4["lambda_Pa"], lam, rtol=1e-3)]
            ref = hit.iloc[0] if len(hit) else None
        if ref is None:
            continue
        row = [study, fmt(lam / 1e7, 5), fmt(m.mu_Pa / 1e7, 5)]
        for k, _, d in _BIOT_COLS:
            r = float(ref[k])
            row += [fmt(_metric(m, k), d), fmt(r, d), fmt(ratio(_metric(m, k), r), 4, "f")]
        rows4.append(tuple(row))
    return (
        Table(tuple(cols3), tuple(rows3),
              "Table 3 (Example 6.2, α_CK = 0, 5, 7; M = 50, τ = 0.01)."),
        Table(tuple(cols4), tuple(rows4),
              "Table 4 (Example 6.3, α_CK = 7, stiffness variants)."),
    )


def biot_cases_table(metrics: Mapping[str, BiotMetrics]) -> Table:
    cols = ["case", *[label for _, label, _ in _BIOT_COLS], "T_eq [s]"]
    rows = []
    for case, m in metrics.items():
        rows.append((case, *[fmt(_metric(m, k), d) for k, _, d in _BIOT_COLS],
                     fmt(m.T_eq, 4)))
    return Table(tuple(cols), tuple(rows),
                 "Example 6.1 driven by each case's κ(η) (no paper counterpart).")


def richardson_comparison(estimates: Mapping[str, pd.DataFrame]) -> Table:
    """Coarse, fine and extrapolated K_ii of the Richardson snapshots (paper units, x1e7)."""
    cols = ["case", "snap", "load [kPa]", "branch", "h_c/h_f", "p", "η coarse", "η fine"]
    for i in range(1, 4):
        k = f"K{i}{i}"
        cols += [f"{k} coarse ×1e7", f"{k} fine ×1e7", f"{k} extrap. ×1e7",
                 f"{k} err. fine", f"{k} GCI"]
    cols.append("converged")
    rows = []
    for case, t in estimates.items():
        for _, r in t.iterrows():
            row = [case, str(r["snap"]).zfill(2), fmt(r["load_kpa"], 4), str(r["branch"]),
                   fmt(r["ratio"], 4), fmt(r["order"], 3), fmt(r["porosity_coarse"], 4),
                   fmt(r["porosity_fine"], 4)]
            for i in range(1, 4):
                k = f"K{i}{i}"
                row += [fmt(1e7 * r[f"{k}_{q}"], 4) for q in ("coarse", "fine", "extrapolated")]
                row += [fmt(100 * r[f"{k}_rel_error_fine"], 3) + " %",
                        fmt(100 * r[f"{k}_gci_fine"], 2) + " %"]
            row.append("yes" if _truthy(r["converged"]) else "NO")
            rows.append(tuple(row))
    return Table(tuple(cols), tuple(rows),
                 "Two-grid Richardson estimate, K [Pa⁻¹ s⁻¹ cm²] ×1e7; err. fine = "
                 "(extrapolated − fine)/extrapolated; GCI = 3 |fine − coarse|/|fine|/(r^p − 1) "
                 "(Roache). The voxel porosity changes with the grid too (η columns).")


def conventions_comparison(tables: Mapping[str, pd.DataFrame],
                           paper: PaperReference | None = None) -> Table:
    """K_ii of the same snapshots under each convention (``comparison/table.csv``), the
    factor against the snapshot's first convention, and the paper's K_ii (x1e7)."""
    cols = ["case", "snap", "load [kPa]", "branch", "conventions", "grid", "η trimmed",
            "η connected", "φ domain"]
    for i in range(1, 4):
        k = f"K{i}{i}"
        cols += [f"{k} ×1e7", f"{k} factor", f"{k} / paper"]
    cols.append("converged")
    rows = []
    for case, t in tables.items():
        ref = paper.case_table(case) if paper is not None else pd.DataFrame()
        for _, r in t.iterrows():
            pr = pd.DataFrame()
            if not ref.empty:
                pr = ref[(ref["load_kpa"] == r["load_kpa"]) & (ref["branch"] == r["branch"])
                         & (ref["removal_set"] == 0)]
            row = [case, str(r["snap"]).zfill(2), fmt(r["load_kpa"], 4), str(r["branch"]),
                   str(r["conventions"]), f"{int(r['grid_n'])}³", fmt(r["porosity"], 4),
                   fmt(r["porosity_connected"], 4), fmt(r["porosity_domain"], 4)]
            for i in range(1, 4):
                k = f"K{i}{i}"
                paper_k = float(pr[k].iloc[0]) if not pr.empty and k in pr else float("nan")
                row += [fmt(1e7 * r[k], 4), fmt(r[f"{k}_factor"], 3),
                        fmt(ratio(r[k], paper_k), 3, "f")]
            row.append("yes" if _truthy(r["converged"]) else "NO")
            rows.append(tuple(row))
    return Table(tuple(cols), tuple(rows),
                 "K [Pa⁻¹ s⁻¹ cm²] ×1e7 of the same snapshot under each convention "
                 "(as-printed: the paper's eqs. 16-20 as printed; hybge-flow3d: what the "
                 "paper's solver HybGe-Flow3D does - clean-up, reflect walls, its upscaling "
                 "formula; docs/upscale.md). factor = K / K of the snapshot's first row; "
                 "φ domain = fluid fraction of the whole cleaned padded domain (the φ of "
                 "the hybge-flow3d formula).")


def not_converged(
    tables: Mapping[str, pd.DataFrame | None], solves: pd.DataFrame | None
) -> list[str]:
    """Human-readable list of the solves/snapshots that did not converge."""
    items: list[str] = []
    seen: set[tuple[str, str]] = set()
    if solves is not None and not solves.empty:
        for _, r in solves[~solves["converged"].astype(bool)].iterrows():
            res = "" if not math.isfinite(float(r["residual"])) else (
                f", residual {float(r['residual']):.2e}")
            items.append(f"({r['case']}) snapshot {r['snap']}, axis {r['axis']}: "
                         f"not converged{res}")
            seen.add((str(r["case"]), str(r["snap"])))
    for case, t in tables.items():
        if t is None:
            continue
        for _, r in t[~t["converged"].astype(bool)].iterrows():
            snap = str(r["snap"]) if "snap" in t.columns else ""
            if (case, snap) in seen:
                continue
            axes = [a for a in "xyz" if f"converged_{a}" in t.columns
                    and not _truthy(r[f"converged_{a}"])]
            where = f", axes {', '.join(axes)}" if axes else ""
            rs = f", removal set {int(r['removal_set'])}" if r["removal_set"] else ""
            items.append(f"({case}) {fmt(r['load_kpa'], 4)} kPa {r['branch']}{rs}"
                         f"{' (snapshot ' + snap + ')' if snap else ''}{where}: table row "
                         "marked not converged")
    return items


def _truthy(v: Any) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes")
    return bool(v) and not (isinstance(v, float) and math.isnan(v))


def build_summary(
    tables: Mapping[str, pd.DataFrame],
    fits: Mapping[str, CKFit],
    paper: PaperReference,
    biot_examples: Mapping[str, BiotMetrics] | None = None,
    biot_cases: Mapping[str, BiotMetrics] | None = None,
    solves: pd.DataFrame | None = None,
    provenance: Mapping[str, Any] | None = None,
    figures: Sequence[str] = (),
    richardson: Mapping[str, pd.DataFrame] | None = None,
    comparison: Mapping[str, pd.DataFrame] | None = None,
    mean_of: Mapping[str, Sequence[str]] | None = None,
) -> Document:
    """The whole summary document.

    Parameters
    ----------
    tables : mapping
        Case -> report table (:func:`flowup.report.data.read_case_table`).
    fits : mapping
        Case -> fit in the paper's units (:func:`flowup.report.data.read_case_fit`).
    paper : PaperReference
        The paper's tables (may be empty).
    biot_examples, biot_cases : mapping, optional
        Study/case -> metrics (:func:`flowup.biot.io.read_metrics`).
    solves : DataFrame, optional
        :func:`flowup.report.data.read_solves` output.
    provenance : mapping, optional
        Key -> value lines of the run's provenance.
    figures : sequence of str
        Figure paths to list.
    richardson : mapping, optional
        Case -> ``richardson/estimate.csv`` table of the cases with a Richardson study.
    comparison : mapping, optional
        Case -> ``comparison/table.csv`` of the cases with a conventions comparison.
    mean_of : mapping, optional
        Case -> the diagonal entries of its mean fit (:func:`ck_comparison`).
    """
    doc = Document("flowup results summary")
    doc.add(Para(
        "Porosity [-], conductivities K [Pa⁻¹ s⁻¹ cm², the paper's units: µ = 1 Pa s, "
        "L = 1 cm] and fits of each case beside the paper's Tables 2-10; ratios are "
        "flowup/paper. K columns are scaled by 1e7 like the paper's tables (C1 by 1e3)."
    ))
    doc.add(Para(
        "Conversion SI -> paper units: the physical conductivity of flowup's grains (radii "
        "as in the paper, whose 1 cm box holds them), K_paper = 1e4 K_SI [m²/(Pa s)] × "
        "µ/(1 Pa s), with no rescaling by flowup's box edge; the K artifacts' K_paper "
        "datasets hold the same values (flowup.fit.units.to_paper_units with the paper's "
        "1 cm box; see docs/figures.md)."
    ))
    doc.add(Para(
        "Porosity columns: η flowup is the rule-I porosity of the trimmed sample (2 % per "
        "face removed; the variable of the fits); η whole grid is the rule-I porosity before "
        "trimming. At the paper's size the paper's η matches the whole-grid value (case A, "
        "100 kPa, 11 520 spheres, 200³: 0.3856 against 0.3852, trimmed 0.3594), so its "
        "tables appear to report the untrimmed porosity; in the small quick box the wall "
        "layer weighs more and the whole-grid value also counts part of the grid's edge cells."
    ))
    if not paper.available:
        doc.add(Para("Paper reference: " + "; ".join(paper.notes or ("not available",))
                     + " - the paper columns are empty."))

    doc.add(Heading(1, "Porosity and conductivity per case (Tables 5-10)"))
    for case, table in tables.items():
        paper_rows = paper.case_table(case)
        doc.add(Heading(2, f"Case {case}"))
        if paper_rows.empty:
            doc.add(Para("The paper has no case of this name: no reference columns."))
        summary = _ratio_summary(table, paper_rows)
        if summary:
            doc.add(Para(summary))
        if table is not None or not paper_rows.empty:
            doc.add(case_comparison(table, paper_rows))

    doc.add(Heading(1, "Carman-Kozeny fits (Table 2)"))
    doc.add(ck_comparison(fits, paper.ck, mean_of))

    if richardson:
        doc.add(Heading(1, "Discretization error of K (Richardson, two grids)"))
        doc.add(richardson_comparison(richardson))

    if comparison:
        doc.add(Heading(1, "Conventions: as printed vs HybGe-Flow3D"))
        doc.add(conventions_comparison(comparison, paper))

    if biot_examples is not None:
        doc.add(Heading(1, "Biot examples (Tables 3 and 4)"))
        t3, t4 = biot_comparison(biot_examples, paper)
        doc.add(t3)
        doc.add(t4)
    if biot_cases:
        doc.add(Heading(1, "Biot with each case's κ(η)"))
        doc.add(biot_cases_table(biot_cases))

    doc.add(Heading(1, "Solves that did not converge"))
    nc = not_converged(tables, solves)
    doc.add(Bullets(tuple(nc)) if nc else Para("None: every Stokes solve found converged."))

    doc.add(Heading(1, "Notes on the reference data"))
    doc.add(Bullets(PAPER_NOTES))

    if figures:
        doc.add(Heading(1, "Figures"))
        doc.add(Bullets(tuple(f"`{f}`" for f in figures)))

    doc.add(Heading(1, "Provenance"))
    prov = dict(provenance or {})
    if paper.directory is not None:
        prov.setdefault("paper reference", reference_label(paper.directory))
    doc.add(Table(("key", "value"), tuple((str(k), str(v)) for k, v in prov.items())))
    return doc


def reference_label(directory: str | os.PathLike) -> str:
    """How the summary names the paper's tables: the shipped ones by their place in the
    package (no machine's path in a summary that may be committed), others as given.

    >>> reference_label(shipped_reference_dir())
    'shipped with flowup (flowup/data/paper)'
    """
    if Path(directory).resolve() == shipped_reference_dir().resolve():
        return "shipped with flowup (flowup/data/paper)"
    return str(directory)


def kmean_ratio(table: pd.DataFrame, paper_rows: pd.DataFrame) -> pd.Series:
    """Mean-K ratio flowup/paper per matched snapshot (index: load, branch, set)."""
    keys = ["load_kpa", "branch", "removal_set"]
    ref = paper_rows.assign(Kref=paper_rows[list(K_DIAG)].mean(axis=1))
    m = table.merge(ref[[*keys, "Kref"]], on=keys)
    return (m[KMEAN_PAPER] / m["Kref"]).set_axis(pd.MultiIndex.from_frame(m[keys]))
