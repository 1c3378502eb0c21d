"""``flowup biot STUDY.yaml [--json] [--output OUT.h5]``: run a 1D nonlinear Biot study.

Prints the Table-3 quantities at the source switch-off time ``t_off``: ``u_inf_mm``
(max |u| in mm), ``p_inf_kpa`` (max |p| in kPa), ``eta_min``, ``eta_max``, and ``T_eq``
(first time level after ``t_off`` with max p below ``p_eq``, default 1 Pa).  With
``--output`` the profiles of u, p, eta, kappa at the stored times go to one HDF5 artifact.
The study format is documented in docs/biot.md.  ``STUDY`` may also be the name of one of
the paper's examples shipped with the package (``flowup biot ex61_ck7``;
:func:`flowup.data.biot_examples_dir`), so that they run from any directory.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from flowup.biot.io import write_result
from flowup.biot.solver import metrics
from flowup.biot.study import StudyError, example_names, load_study
from flowup.data import biot_examples_dir
from flowup.io import ArtifactError, provenance


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flowup biot",
        description="Run a 1D nonlinear Biot study (paper §6): P1 displacement, cell-centred "
        "pressure, RT0/CCFD flux, backward Euler, time-lagged kappa(eta).",
    )
    shipped = ", ".join(example_names())
    parser.add_argument("study", help="study YAML file (see docs/biot.md), or the name of a "
                        f"shipped example: {shipped}")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--output", "-o", help="write profiles/series to this HDF5 file")
    parser.add_argument("--method", choices=("banded", "three_field"), default="banded",
                        help="linear solver path (default banded; three_field = full block "
                        "system (24) with scipy.sparse, slower, for checks)")
    return parser


def study_path(study: str) -> Path:
    """``study`` as given when it is a file, else the shipped example of that name (a name
    that is neither is returned as given, so that the error names it)."""
    given = Path(study)
    shipped = biot_examples_dir() / f"{study}.yaml"
    if not given.exists() and given.name == study and shipped.is_file():
        return shipped
    return given


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        study = load_study(study_path(args.study))
    except StudyError as exc:
        print(f"flowup biot: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        result = study.run(method=args.method)
    except (RuntimeError, FloatingPointError, ValueError) as exc:
        print(f"flowup biot: error: {args.study}: simulation failed: {exc}", file=sys.stderr)
        return 1
    elapsed = time.perf_counter() - t0
    m = metrics(result)
    if args.output:
        try:
            write_result(result, args.output, provenance(config=study.config), study.config)
        except (ArtifactError, OSError) as exc:
            print(f"flowup biot: error: {exc}", file=sys.stderr)
            return 1
    if args.json:
        print(json.dumps({"study": study.name, **m, "wall_time_s": elapsed}, indent=2))
    else:
        p = study.params
        print(f"study {study.name}: M={p.n_cells} tau={p.tau:g} s, {p.n_steps} steps, "
              f"permeability {result.permeability.get('model')}, {elapsed:.3f} s")
        print(f"  at t = {m['t_at']:g} s: ||u||_inf = {m['u_inf_mm']:.6f} mm, "
              f"||p||_inf = {m['p_inf_kpa']:.6f} kPa, eta in "
              f"[{m['eta_min']:.6f}, {m['eta_max']:.6f}]")
        t_eq = "not reached" if m["T_eq"] is None else f"{m['T_eq']:g} s"
        print(f"  T_eq (max p < {p.p_eq_tol:g} Pa after t_off) = {t_eq}; "
              f"mass balance error {m['mass_balance_error']:.2e} m")
        if args.output:
            print(f"  wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
