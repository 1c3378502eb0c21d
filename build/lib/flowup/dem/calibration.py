"""Calibration study of the DEM protocol (docs/dem-calibration.md).

Runs the real chain (packing -> preparation -> oedometric levels, via :mod:`flowup.dem.stage`)
for a few material/preparation variants on a short load path and tabulates the porosity
at 100 kPa, the compaction ``d_eta = eta_L(100) - eta_L(1000)`` and the hysteresis
``eta_L(sigma) - eta_U(sigma)`` (positive = unloading branch below loading).

``python -m flowup.dem.calibration OUTDIR [--variants name,...]`` writes ``OUTDIR/study.csv``
(one row per variant and level) and ``OUTDIR/summary.csv``; ``--plot`` makes the figure.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import flowup.config as fcfg
from flowup.dem.stage import prepare, run_level, write_packing

#: short load path of the study (kPa): loading to 1000, unloading to 100
STUDY_LOADS = [100, 400, 700, 1000, 700, 400, 100]

QUARTZ_G = 2.9e10
G50 = QUARTZ_G / 50
#: the variant that the schema defaults reproduce
CHOSEN = "G=450 MPa, prep mu 0.05"
#: every variant states the keys it studies explicitly, so that it keeps its meaning when the
#: schema defaults change; "default" = the calibrated defaults of the schema
VARIANTS: dict[str, dict[str, Any]] = {
    "paper_material": {"shear_modulus": QUARTZ_G, "preparation_friction": 0.5,
                       "initial_porosity": 0.40},
    "quartz_loose_prep": {"shear_modulus": QUARTZ_G, "preparation_friction": 0.0,
                          "initial_porosity": 0.45},
    "G/10": {"shear_modulus": QUARTZ_G / 10, "preparation_friction": 0.0,
             "initial_porosity": 0.45},
    "G/50": {"shear_modulus": G50, "preparation_friction": 0.0,
                       "initial_porosity": 0.45},
    "G/100": {"shear_modulus": QUARTZ_G / 100, "preparation_friction": 0.0,
              "initial_porosity": 0.45},
    "G/50, prep mu 0.1": {"shear_modulus": G50, "preparation_friction": 0.1,
                          "initial_porosity": 0.45},
    "G/50, prep mu 0.5": {"shear_modulus": G50, "preparation_friction": 0.5,
                          "initial_porosity": 0.45},
    "G/50, eta0 0.40": {"shear_modulus": G50, "preparation_friction": 0.0,
                        "initial_porosity": 0.40},
    "G/50, x3 equilibration": {"shear_modulus": G50, "preparation_friction": 0.0,
                               "initial_porosity": 0.45, "equilibration_multiplier": 3},
    "G=400 MPa, eta0 0.45": {"shear_modulus": 4.0e8, "preparation_friction": 0.0,
                             "initial_porosity": 0.45},
    "G=400 MPa, eta0 0.40": {"shear_modulus": 4.0e8, "preparation_friction": 0.0,
                             "initial_porosity": 0.40},
    "G=400 MPa, prep mu 0.1": {"shear_modulus": 4.0e8, "preparation_friction": 0.1,
                               "initial_porosity": 0.45},
    "G=500 MPa, prep mu 0.05": {"shear_modulus": 5.0e8, "preparation_friction": 0.05,
                                "initial_porosity": 0.45},
    "G=450 MPa, prep mu 0.05": {"shear_modulus": 4.5e8, "preparation_friction": 0.05,
                                "initial_porosity": 0.45},
}


def base_dem(config_path: str = "config/cases.yaml", case: str = "A") -> dict[str, Any]:
    """Resolved ``dem`` section of a case (defaults of the schema and the profile)."""
    return dict(fcfg.resolve_cases(fcfg.load_config(config_path))[case]["dem"])


def run_variant(name: str, dem: dict[str, Any], outdir: Path,
                loads: list[float] = STUDY_LOADS) -> list[dict[str, Any]]:
    """Run one variant; return one row per level (level 0 = hydrostatic state)."""
    safe = "".join(c if c.isalnum() else "_" for c in name)
    d = outdir / safe
    d.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    write_packing(d / "packing.data", dem)
    res = prepare(d / "packing.data", dem, d / "level_00.restart", d / "snap_00.h5",
                  d / "liggghts_00.log", d / "deck_00.in", case=safe)
    rows = [_row(name, res, 0, dem["sigma0_kpa"], "H", time.perf_counter() - t0)]
    peak = loads.index(max(loads))
    for k, load in enumerate(loads, 1):
        t0 = time.perf_counter()
        info = {"snap": f"{k:02d}", "level": k, "load_kpa": load,
                "branch": "L" if k - 1 <= peak else "U"}
        res = run_level(d / f"level_{k - 1:02d}.restart", d / f"snap_{k - 1:02d}.h5", dem, info,
                        d / f"level_{k:02d}.restart", d / f"snap_{k:02d}.h5",
                        d / f"liggghts_{k:02d}.log", d / f"deck_{k:02d}.in", case=safe)
        rows.append(_row(name, res, k, load, info["branch"], time.perf_counter() - t0))
    return rows


def _row(name: str, res: Any, level: int, load: float, branch: str, wall: float) -> dict:
    from flowup.dem.snapshot import snapshot_datasets

    ds = snapshot_datasets(res.snapshot)
    return {"variant": name, "level": level, "load_kpa": load, "branch": branch,
            "porosity": float(ds["porosity"][0]), "overlap_fraction":
            float(ds["overlap_fraction"][0]), "coordination": float(ds["coordination_number"][0]),
            "steps": res.snapshot.steps, "wall_s": round(wall, 2), "n": len(res.snapshot.radii)}


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per variant: eta_L(100), d_eta(100->1000), mean and at-100 hysteresis, steps, time."""
    out = []
    for name in dict.fromkeys(r["variant"] for r in rows):
        rs = [r for r in rows if r["variant"] == name]
        load_l = {r["load_kpa"]: r["porosity"] for r in rs if r["branch"] == "L"}
        load_u = {r["load_kpa"]: r["porosity"] for r in rs if r["branch"] == "U"}
        hyst = [load_l[s] - load_u[s] for s in load_u if s in load_l]
        out.append({
            "variant": name, "n": rs[0]["n"], "eta_hydrostatic": rs[0]["porosity"],
            "eta_L100": load_l.get(100), "d_eta": load_l.get(100, 0) - load_l.get(1000, 0),
            "hyst_mean": sum(hyst) / len(hyst) if hyst else None,
            "hyst_100": (load_l[100] - load_u[100]) if 100 in load_u else None,
            "overlap_1000": next((r["overlap_fraction"] for r in rs if r["load_kpa"] == 1000),
                                 None),
            "steps_per_level": sum(r["steps"] for r in rs[1:]) / max(1, len(rs) - 1),
            "wall_s": sum(r["wall_s"] for r in rs),
        })
    return out


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot(study_csv: Path, out_png: Path, paper_csv: Path | None = None,
         paper_size_csv: Path | None = None) -> None:
    """Porosity vs load of every variant (filled: loading, open: unloading) + paper case A;
    a third panel with paper-size runs (``paper_size_csv``: variant, load_kpa, branch,
    porosity) when given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(study_csv)))
    names = list(dict.fromkeys(r["variant"] for r in rows))
    big = paper_size_csv is not None and Path(paper_size_csv).exists()
    fig, all_axes = plt.subplots(1, 3 if big else 2, figsize=(18 if big else 13, 5.5))
    axes = all_axes[:2]
    palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#bcbd22",
               "#17becf", "#7f7f7f", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173",
               "#3182bd", "#31a354"]
    for k, name in enumerate(names):
        rs = [r for r in rows if r["variant"] == name and r["branch"] in "LU"]
        color = "#d62728" if name == CHOSEN else palette[k % len(palette)]
        lw = 2.6 if name == CHOSEN else 1.2
        for ax in axes:
            for br, mk, fc in (("L", "o-", color), ("U", "s--", "white")):
                pts = [(float(r["load_kpa"]), float(r["porosity"])) for r in rs
                       if r["branch"] == br]
                if br == "U":
                    last_l = [p for p in [(float(r["load_kpa"]), float(r["porosity"]))
                                          for r in rs if r["branch"] == "L"]][-1:]
                    pts = last_l + pts
                if not pts:
                    continue
                x, y = zip(*pts, strict=True)
                eta100 = next(float(r["porosity"]) for r in rs if r["branch"] == "L")
                yy = [v - eta100 for v in y] if ax is axes[1] else y
                ax.plot(x, yy, mk, color=color, mfc=fc, ms=5, lw=lw,
                        label=(name + (" = default" if name == CHOSEN else ""))
                        if br == "L" else None)
    if paper_csv is not None and Path(paper_csv).exists():
        pr = [r for r in csv.DictReader(open(paper_csv)) if r["case"] == "A"]
        x = [float(r["load_kPa"]) for r in pr]
        y = [float(r["porosity"]) for r in pr]
        for ax in axes:
            yy = [v - y[0] for v in y] if ax is axes[1] else y
            ax.plot(x, yy, "k:", lw=2.5, label="paper, case A (Table 5), 19 levels")
    axes[0].set_ylabel("porosity")
    axes[1].set_ylabel("porosity - porosity(100 kPa, loading)")
    for ax in axes:
        ax.set_xlabel("vertical stress (kPa)")
        ax.grid(alpha=0.3)
    axes[0].set_title("quick profile, case A packing (filled: loading, open: unloading)")
    axes[1].set_title("compaction relative to 100 kPa")
    axes[1].legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    if big:
        ax = all_axes[2]
        prow = list(csv.DictReader(open(paper_size_csv)))
        for k, name in enumerate(dict.fromkeys(r["variant"] for r in prow)):
            rs = [r for r in prow if r["variant"] == name]
            color = "#d62728" if "default" in name else palette[k % len(palette)]
            for br, mk, fc in (("L", "o-", color), ("U", "s--", "white")):
                pts = [(float(r["load_kpa"]), float(r["porosity"])) for r in rs
                       if r["branch"] == br]
                if br == "U":
                    pts = [p for p in [(float(r["load_kpa"]), float(r["porosity"]))
                                       for r in rs if r["branch"] == "L"]][-1:] + pts
                if pts:
                    x, y = zip(*pts, strict=True)
                    ax.plot(x, y, mk, color=color, mfc=fc, ms=4,
                            lw=2.2 if "default" in name else 1.2,
                            label=name if br == "L" else None)
        if paper_csv is not None and Path(paper_csv).exists():
            pr = [r for r in csv.DictReader(open(paper_csv)) if r["case"] == "A"]
            ax.plot([float(r["load_kPa"]) for r in pr], [float(r["porosity"]) for r in pr],
                    "k:", lw=2.5, label="paper, case A (Table 5)")
        ax.set_title("paper size (L = 1 cm, 11 520 spheres)")
        ax.set_xlabel("vertical stress (kPa)")
        ax.set_ylabel("porosity")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m flowup.dem.calibration", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("outdir")
    ap.add_argument("--variants", default=";".join(VARIANTS), help="names separated by ';'")
    ap.add_argument("--config", default="config/cases.yaml")
    ap.add_argument("--plot", metavar="PNG", help="only plot OUTDIR/study.csv into PNG")
    ap.add_argument("--paper", default=None,
                    help="the paper's upscaling table (default: the one shipped with flowup)")
    ap.add_argument("--paper-size", help="CSV of paper-size runs for a third panel")
    args = ap.parse_args(argv)
    out = Path(args.outdir)
    if args.plot:
        from flowup.report.paper import UPSCALING_CSV, shipped_reference_dir

        paper = Path(args.paper) if args.paper else shipped_reference_dir() / UPSCALING_CSV
        plot(out / "study.csv", Path(args.plot), paper,
             Path(args.paper_size) if args.paper_size else None)
        return 0
    out.mkdir(parents=True, exist_ok=True)
    study = out / "study.csv"
    rows: list[dict[str, Any]] = list(csv.DictReader(open(study))) if study.exists() else []
    for key in ("level", "steps", "n"):
        for r in rows:
            r[key] = int(r[key])
    for key in ("load_kpa", "porosity", "overlap_fraction", "coordination", "wall_s"):
        for r in rows:
            r[key] = float(r[key])
    done = {r["variant"] for r in rows}
    for name in args.variants.split(";"):
        if name in done:
            continue
        dem = base_dem(args.config)
        dem.update(VARIANTS[name])
        print(f"variant {name}: {json.dumps(VARIANTS[name])}", flush=True)
        rows += run_variant(name, dem, out)
        _write_csv(study, rows)
        _write_csv(out / "summary.csv", summarize(rows))
        print(json.dumps(summarize(rows)[-1]), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
