"""Steps in porosity and K against load, before/after a grid change (issue 11, docs/pore.md).

Reads ``<results>/<case>/fit/table.csv`` and ``ck_fit.json`` of two runs over the same DEM
snapshots and prints Markdown tables: the trimmed porosity and mean K_ii per load, their
residuals from a smooth trend (a quadratic in the load per branch; the 1000 kPa point
belongs to both), the largest step error between neighbouring loads relative to that
trend, and the Carman-Kozeny fit (alpha1, r^2, rms of ln K residuals). Run by hand::

    .venv/bin/python benchmarks/study_spacing_steps.py BEFORE/results AFTER/results A B2
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import pandas as pd


def load(root: str, case: str) -> tuple[pd.DataFrame, dict]:
    t = pd.read_csv(f"{root}/{case}/fit/table.csv", dtype={"snap": str})
    t["Kmean"] = t[["K11", "K22", "K33"]].mean(axis=1)
    with open(f"{root}/{case}/fit/ck_fit.json") as fh:
        return t, json.load(fh)


def trend_resid(load_kpa: np.ndarray, y: np.ndarray, branch: np.ndarray) -> np.ndarray:
    """Residual from a quadratic in the load, fitted per branch (1000 kPa in both)."""
    r = np.full(len(y), np.nan)
    for b in ("L", "U"):
        idx = np.flatnonzero((branch == b) | (load_kpa == 1000))
        res = y[idx] - np.polyval(np.polyfit(load_kpa[idx], y[idx], 2), load_kpa[idx])
        keep = np.ones(idx.size, bool) if b == "L" else load_kpa[idx] != 1000
        r[idx[keep]] = res[keep]
    return r


def fit_line(g: dict) -> str:
    raw = g["raw"]
    return (f"{g['alpha1']:.2f} ± {raw['exponent_se']:.2f}, {raw['r2']:.3f}, "
            f"{raw['rmse_log']:.4f}")


def report(case: str, before: str, after: str) -> None:
    tb, fb = load(before, case)
    ta, fa = load(after, case)
    if list(tb.snap) != list(ta.snap):
        raise SystemExit(f"{case}: the two runs have different snapshots")
    lk = tb.load_kpa.to_numpy(float)
    br = tb.branch.to_numpy()
    eb, ea = tb.porosity.to_numpy(), ta.porosity.to_numpy()
    kb, ka = tb.Kmean.to_numpy(), ta.Kmean.to_numpy()
    rb, ra = trend_resid(lk, np.log(kb), br), trend_resid(lk, np.log(ka), br)
    print(f"\n### {case}\n")
    print("| snap | load | η before | η after | Δη before | Δη after | K̄ before | K̄ after "
          "| ln K̄ resid before | after |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for i in range(len(tb)):
        d1 = "" if i == 0 else f"{eb[i] - eb[i - 1]:+.4f}"
        d2 = "" if i == 0 else f"{ea[i] - ea[i - 1]:+.4f}"
        print(f"| {tb.snap[i]} | {lk[i]:.0f} {br[i]} | {eb[i]:.4f} | {ea[i]:.4f} | {d1} | "
              f"{d2} | {kb[i] * 1e10:.3f} | {ka[i] * 1e10:.3f} | {rb[i]:+.4f} | {ra[i]:+.4f} |")
    print("\n| metric | before | after |\n|---|---|---|")
    series = [("η", eb, ea), ("ln K̄", np.log(kb), np.log(ka))]
    series += [(f"ln {k}", np.log(tb[k].to_numpy()), np.log(ta[k].to_numpy()))
               for k in ("K11", "K22", "K33")]
    for name, yb, ya in series:
        r1, r2 = trend_resid(lk, yb, br), trend_resid(lk, ya, br)
        print(f"| {name}: max abs residual from the trend | {np.nanmax(np.abs(r1)):.4f} | "
              f"{np.nanmax(np.abs(r2)):.4f} |")
        print(f"| {name}: max step error vs the trend | {np.nanmax(np.abs(np.diff(r1))):.4f} "
              f"| {np.nanmax(np.abs(np.diff(r2))):.4f} |")
    for comp in ("mean", "K11", "K22", "K33"):
        gb = fb["mean"] if comp == "mean" else fb["components"][comp]
        ga = fa["mean"] if comp == "mean" else fa["components"][comp]
        print(f"| CK fit {comp}: α1 ± se, r², rms ln K | {fit_line(gb)} | {fit_line(ga)} |")
    kk = [", ".join(f"{t[k][0] * 1e10:.3f}" for k in ("K11", "K22", "K33")) for t in (tb, ta)]
    print(f"| K11, K22, K33 at snap {tb.snap[0]} [1e-10 m²/(Pa s)] | {kk[0]} | {kk[1]} |")
    print(f"| η at snap {tb.snap[0]} | {eb[0]:.4f} | {ea[0]:.4f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", help="results directory of the reference run")
    ap.add_argument("after", help="results directory of the new run")
    ap.add_argument("cases", nargs="+")
    args = ap.parse_args()
    for case in args.cases:
        report(case, args.before, args.after)


if __name__ == "__main__":
    main()
