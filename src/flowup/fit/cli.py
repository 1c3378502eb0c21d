"""``flowup fit TABLE [--json] [--case NAME] [--eta0 X] [--K0 Y]``: Carman-Kozeny fits.

Reads a table (CSV, or a fit-stage ``table.h5``) with columns ``porosity``, ``K11``,
``K22``, ``K33`` (or the paper's ``K11_e7``... = K x 1e7), optional ``branch``/``phase``,
``load_kpa``/``load_kPa``, ``converged``, ``case``, and prints ``C1, alpha1, C2, alpha2,
eta0`` with standard errors and 95 % intervals.  Conductivities (and so ``C1``, ``C2``,
``K0``) are in the units of the table.  With a ``case`` column and no ``--case`` every
case is fitted.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import numpy as np
import pandas as pd

from flowup.fit.carman_kozeny import CKFit, fit_table, reference_state
from flowup.fit.io import TableError, json_safe, read_table


def _summary(name: str | None, fits: Any) -> dict[str, Any]:
    m: CKFit = fits.mean
    raw, nrm = m.raw, m.normalized
    out: dict[str, Any] = {"case": name}
    out.update(
        C1=raw.prefactor,
        C1_se=raw.prefactor_se,
        C1_ci=list(raw.prefactor_ci),
        alpha1=raw.exponent,
        alpha1_se=raw.exponent_se,
        alpha1_ci=list(raw.exponent_ci),
        r2_1=raw.r2,
    )
    if nrm is not None:
        out.update(
            C2=nrm.prefactor,
            C2_se=nrm.prefactor_se,
            C2_ci=list(nrm.prefactor_ci),
            alpha2=nrm.exponent,
            alpha2_se=nrm.exponent_se,
            alpha2_ci=list(nrm.exponent_ci),
            r2_2=nrm.r2,
            normalized_anchored=nrm.anchored,
        )
    else:
        out.update(C2=None, alpha2=None)
    out.update(eta0=m.eta0, K0=m.K0, n=fits.n_rows, n_excluded=fits.n_excluded,
               mean_of=list(fits.mean_of))
    out["components"] = {
        k: {"C1": f.C1, "alpha1": f.alpha1, "C2": f.C2, "alpha2": f.alpha2}
        for k, f in fits.components.items()
    }
    out["branches"] = {
        k: {"C1": f.C1, "alpha1": f.alpha1, "C2": f.C2, "alpha2": f.alpha2}
        for k, f in fits.branches.items()
    }
    return json_safe(out)


def _fmt(x: Any, spec: str) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-"
    return format(x, spec)


def _human(rows: list[dict[str, Any]]) -> str:
    head = (
        f"{'case':<6} {'C1':>11} {'+-95%':>21} {'alpha1':>7} {'+-':>6} "
        f"{'C2':>11} {'alpha2':>7} {'+-':>6} {'eta0':>9} {'n':>3} {'R2_1':>6}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        a1_hw = (r["alpha1_ci"][1] - r["alpha1_ci"][0]) / 2 if r.get("alpha1_ci") else None
        a2_hw = (
            (r["alpha2_ci"][1] - r["alpha2_ci"][0]) / 2
            if r.get("alpha2_ci") and r["alpha2_ci"][0] is not None
            else None
        )
        ci = r["C1_ci"]
        ci_txt = f"[{_fmt(ci[0], '.3e')},{_fmt(ci[1], '.3e')}]"
        lines.append(
            f"{str(r['case'] or '-'):<6} {_fmt(r['C1'], '11.4e')} {ci_txt:>21} "
            f"{_fmt(r['alpha1'], '7.3f')} {_fmt(a1_hw, '6.3f')} "
            f"{_fmt(r.get('C2'), '11.4e')} {_fmt(r.get('alpha2'), '7.3f')} "
            f"{_fmt(a2_hw, '6.3f')} {_fmt(r.get('eta0'), '9.6f')} {r['n']:>3d} "
            f"{_fmt(r['r2_1'], '6.3f')}"
        )
    lines.append(
        "K = C1 eta^alpha1 ; K = C2 (eta/eta0)^alpha2 (C2 anchored at the measured K0 of the "
        "reference snapshot when known); C in the units of the table's K."
    )
    for r in rows:
        if len(r["mean_of"]) < 3:
            lines.append(f"case {r['case'] or '-'}: K is the mean of "
                         f"{', '.join(r['mean_of'])} only (the axes solved).")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flowup fit",
        description="Carman-Kozeny fits K = C1 eta^alpha1 and K = C2 (eta/eta0)^alpha2 of a "
        "porosity/conductivity table (least squares in log-log space on the mean of "
        "K11, K22, K33; 95%% t intervals).",
    )
    parser.add_argument("table", help="CSV (or fit-stage .h5) with porosity, K11, K22, K33 "
                        "(or K11_e7.. = K x 1e7), optional branch/phase, load_kpa/load_kPa, case")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--case", help="fit only this case (needs a 'case' column)")
    parser.add_argument("--eta0", type=float, help="reference porosity (default: row at "
                        "100 kPa on loading)")
    parser.add_argument("--K0", type=float, help="anchor conductivity at eta0, in the "
                        "table's units (default: that row's mean diagonal)")
    parser.add_argument("--confidence", type=float, default=0.95,
                        help="confidence level of the intervals (default 0.95)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        table = read_table(args.table)
    except (TableError, OSError) as exc:
        print(f"flowup fit: error: {exc}", file=sys.stderr)
        return 2
    groups: list[tuple[str | None, pd.DataFrame]]
    if args.case is not None:
        if "case" not in table.columns:
            print(f"flowup fit: error: {args.table}: --case given but no 'case' column",
                  file=sys.stderr)
            return 2
        sel = table[table["case"] == args.case]
        if sel.empty:
            have = ", ".join(dict.fromkeys(table["case"]))
            print(f"flowup fit: error: {args.table}: no rows for case {args.case!r} "
                  f"(cases: {have})", file=sys.stderr)
            return 2
        groups = [(args.case, sel)]
    elif "case" in table.columns:
        groups = [(str(c), table[table["case"] == c]) for c in dict.fromkeys(table["case"])]
    else:
        groups = [(None, table)]
    rows = []
    for name, df in groups:
        try:
            fits = fit_table(df, reference=reference_state(df), eta0=args.eta0, K0=args.K0,
                             confidence=args.confidence)
        except (ValueError, KeyError) as exc:
            print(f"flowup fit: error: {args.table}: case {name}: {exc}", file=sys.stderr)
            return 1
        rows.append(_summary(name, fits))
    if args.json:
        obj: Any = rows[0] if len(rows) == 1 else {r["case"]: r for r in rows}
        print(json.dumps(obj, indent=2))
    else:
        print(_human(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
