"""``flowup status [RESULTS_DIR]``: per case, which artifacts are done, failed or pending.

Reads only the results tree (and ``config/cases.yaml`` for the expected counts, when
found; ``logs/`` for failed jobs) -- no Snakemake internals, so it works while a run is in
progress, after it, or on a copied results directory.

A job counts as **failed** when a ``*.failed`` marker lies beside its output, when its log
(``logs/<stage>/<case>/<name>.log``) reports an error and the output ``<name>.*`` is
absent or older than the log, when its artifact cannot be read, or -- for Stokes solves --
when the artifact says ``converged = False``. The last lines give the disk use per stage
and per case (:func:`disk_usage`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flowup.io import ArtifactError

ERROR_PATTERN = re.compile(
    r"Traceback \(most recent call last\)|\bError\b|\bERROR\b|^error:|Exception|NotImplemented",
    re.MULTILINE,
)
SNAP_RE = re.compile(r"^snap_(?P<snap>\d\d(?:r\d)?)\.h5$")
SOLID_RE = re.compile(r"^solid_(?P<snap>\d\d(?:r\d)?)\.h5$")
FLUID_RE = re.compile(r"^fluid_(?P<snap>\d\d(?:r\d)?)_(?P<axis>[xyz])\.h5$")
STOKES_RE = re.compile(r"^stokes_(?P<snap>\d\d(?:r\d)?)_(?P<axis>[xyz])\.h5$")
K_RE = re.compile(r"^K_(?P<snap>\d\d(?:r\d)?)\.h5$")


@dataclass
class Count:
    """Done / expected of one kind of artifact (expected -1: unknown without a config)."""

    done: int = 0
    expected: int = -1
    failed: int = 0

    @property
    def pending(self) -> int:
        if self.expected < 0:
            return 0
        return max(self.expected - self.done - self.failed, 0)

    def text(self) -> str:
        exp = "?" if self.expected < 0 else str(self.expected)
        out = f"{self.done}/{exp}"
        if self.failed:
            out += f" ({self.failed} failed)"
        return out

    def as_dict(self) -> dict[str, int]:
        return {"done": self.done, "expected": self.expected, "failed": self.failed,
                "pending": self.pending}


@dataclass
class CaseStatus:
    """Status of one case."""

    case: str
    snapshots: Count = field(default_factory=Count)
    geometries: Count = field(default_factory=Count)
    domains: Count = field(default_factory=Count)
    solves: Count = field(default_factory=Count)
    not_converged: list[str] = field(default_factory=list)
    conductivities: Count = field(default_factory=Count)
    table: Count = field(default_factory=lambda: Count(expected=1))
    fit: Count = field(default_factory=lambda: Count(expected=1))
    biot: Count = field(default_factory=lambda: Count(expected=1))
    # the Richardson estimate (expected 1 when the case lists richardson.snapshots)
    richardson: Count = field(default_factory=lambda: Count(expected=0))
    failed: list[str] = field(default_factory=list)

    COUNTS = ("snapshots", "geometries", "domains", "solves", "conductivities", "table", "fit",
              "biot", "richardson")

    @property
    def state(self) -> str:
        if self.failed or self.not_converged:
            return "failed"
        counts = [getattr(self, c) for c in self.COUNTS]
        if all(c.expected >= 0 and c.done >= c.expected for c in counts):
            return "done"
        if not any(c.done for c in counts):
            return "pending"
        return "in progress"

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"case": self.case, "state": self.state}
        for c in self.COUNTS:
            out[c] = getattr(self, c).as_dict()
        out["solves"]["not_converged"] = len(self.not_converged)
        out["not_converged"] = list(self.not_converged)
        out["failed"] = list(self.failed)
        return out


def _files(directory: Path, pattern: re.Pattern[str]) -> dict[str, Path]:
    if not directory.is_dir():
        return {}
    return {f.name: f for f in sorted(directory.iterdir()) if pattern.match(f.name)}


def _converged(path: Path) -> bool | None:
    """``converged`` of a Stokes summary (:func:`flowup.flow.io.read_stokes_summary`);
    None when unreadable."""
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    from flowup.flow.io import read_stokes_summary

    try:
        return read_stokes_summary(path).converged
    except ArtifactError:
        return None


def _readable(path: Path) -> bool:
    """Whether a conductivity artifact reads (:func:`flowup.upscale.io.read_conductivity`)."""
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    from flowup.upscale.io import read_conductivity

    try:
        read_conductivity(path)
    except ArtifactError:
        return False
    return True


def failed_markers(directory: Path) -> list[Path]:
    """``*.failed`` files under ``directory``."""
    if not directory.is_dir():
        return []
    return sorted(directory.rglob("*.failed"))


CHAIN_STAGES = ("pore", "flow", "upscale")  # the stages of the chain wildcard (workflow)


def failed_logs(log_dir: Path, case: str, results_case_dir: Path) -> list[str]:
    """Logs of ``case`` that report an error while their output is missing or older."""
    out: list[str] = []
    if not log_dir.is_dir():
        return out
    # outputs keyed by stem; the Richardson and comparison chains (results/<case>/<chain>
    # <stage>/..., logs/<stage>/<case>/<chain>...; chain e.g. "richardson/n96/") reuse the
    # main chain's stems, so they are keyed "<chain><stem>"
    outputs: dict[str, float] = {}
    if results_case_dir.is_dir():
        for f in results_case_dir.rglob("*"):
            if f.is_file() and not f.name.endswith(".failed"):
                rel = f.relative_to(results_case_dir).parts
                at = next((i for i, d in enumerate(rel[:-1]) if d in CHAIN_STAGES), 0)
                stem = "".join(f"{d}/" for d in rel[:at]) + f.name.split(".", 1)[0]
                outputs[stem] = max(outputs.get(stem, 0.0), f.stat().st_mtime)
    for stage_dir in sorted(p for p in log_dir.iterdir() if p.is_dir()):
        case_logs = stage_dir / case
        if not case_logs.is_dir():
            continue
        for log in sorted(case_logs.rglob("*.log")):
            try:
                text = log.read_text(errors="replace")
            except OSError:
                continue
            if not ERROR_PATTERN.search(text):
                continue
            rel = log.relative_to(case_logs).parts
            stem = "".join(f"{d}/" for d in rel[:-1]) + log.name.split(".", 1)[0]
            if outputs.get(stem, 0.0) < log.stat().st_mtime:
                out.append(str(log))
    return out


def _expected(config_paths: list[Path]) -> dict[str, dict[str, Any]]:
    """Per case: snaps and axes from cases.yaml and its overlays (empty when absent)."""
    if not config_paths or not config_paths[0].is_file():
        return {}
    from flowup import config as fcfg

    cases = fcfg.resolve_cases(fcfg.load_configs(config_paths))
    out = {}
    for name, case in cases.items():
        snaps = [s.snap for s in fcfg.snapshots(case, cases)]
        out[name] = {"snaps": snaps, "axes": list(case["flow"]["axes"]),
                     "richardson": bool(case["richardson"]["snapshots"])}
    return out


def case_status(
    results: Path, case: str, expected: dict[str, Any] | None, log_dir: Path | None
) -> CaseStatus:
    """Status of one case from the results tree."""
    root = results / case
    st = CaseStatus(case)
    snaps = expected["snaps"] if expected else None
    axes = expected["axes"] if expected else None
    if snaps is not None:
        n_axes = len(axes or ())
        st.snapshots.expected = len(snaps)
        st.geometries.expected = len(snaps)
        # rule pore_geometry writes the domain of every axis, solved or not
        st.domains.expected = len(snaps) * 3
        st.solves.expected = len(snaps) * n_axes
        st.conductivities.expected = len(snaps)

    def keep(name: str, pattern: re.Pattern[str]) -> bool:
        m = pattern.match(name)
        return bool(m) and (snaps is None or m["snap"] in snaps)

    st.snapshots.done = sum(keep(n, SNAP_RE) for n in _files(root / "dem", SNAP_RE))
    st.geometries.done = sum(keep(n, SOLID_RE) for n in _files(root / "pore", SOLID_RE))
    st.domains.done = sum(keep(n, FLUID_RE) for n in _files(root / "pore", FLUID_RE))
    for name, path in _files(root / "flow", STOKES_RE).items():
        if not keep(name, STOKES_RE):
            continue
        conv = _converged(path)
        if conv is None:
            st.solves.failed += 1
            st.failed.append(f"{path} (unreadable)")
        elif conv:
            st.solves.done += 1
        else:
            st.solves.failed += 1
            st.not_converged.append(name[len("stokes_"): -len(".h5")])
    for name, path in _files(root / "upscale", K_RE).items():
        if not keep(name, K_RE):
            continue
        if _readable(path):
            st.conductivities.done += 1
        else:
            st.conductivities.failed += 1
            st.failed.append(f"{path} (unreadable)")
    from flowup.biot.io import read_metrics
    from flowup.fit.io import read_fit, read_fit_table

    for count, path, reader in ((st.table, root / "fit" / "table.csv", read_fit_table),
                                (st.fit, root / "fit" / "ck_fit.json", read_fit),
                                (st.biot, results / "biot" / "cases" / f"{case}.json",
                                 read_metrics)):
        if path.is_file():
            try:
                reader(path)
            except (ArtifactError, ValueError) as exc:
                count.failed = 1
                st.failed.append(f"{path} (unreadable: {exc})")
            else:
                count.done = 1
    if expected and expected.get("richardson"):
        st.richardson.expected = 1
    st.richardson.done = int((root / "richardson" / "estimate.csv").is_file())
    for fine in sorted((root / "richardson").glob("n*/flow")):
        for name, path in _files(fine, STOKES_RE).items():
            if not _converged(path):
                st.not_converged.append(f"{fine.parent.name}/{name[len('stokes_'): -3]}")
    markers = failed_markers(root) + [
        p for p in failed_markers(results / "biot" / "cases") if p.name.startswith(f"{case}.")
    ]
    st.failed += [str(p) for p in markers]
    if log_dir is not None:
        st.failed += failed_logs(log_dir, case, root)
    return st


def biot_studies(results: Path) -> list[str]:
    """Expected Biot examples: the shipped studies the workflow runs
    (:func:`flowup.biot.study.example_names`), plus any other study found in the results."""
    from flowup.biot.study import example_names

    studies = example_names()
    ex = results / "biot" / "examples"
    if ex.is_dir():
        studies += sorted({p.name.split(".", 1)[0] for p in ex.iterdir()
                           if p.suffix in (".json", ".failed")} - set(studies))
    return studies


def biot_examples_status(
    results: Path, log_dir: Path | None, studies: list[str] | None = None
) -> dict[str, str]:
    """``{study: "done" | "failed" | "pending"}`` of the Biot examples."""
    out = {}
    ex = results / "biot" / "examples"
    if studies is None:
        studies = biot_studies(results)
    for study in studies:
        if (ex / f"{study}.failed").exists() or (ex / f"{study}.json.failed").exists():
            out[study] = "failed"
        elif (ex / f"{study}.json").is_file():
            out[study] = "done"
        else:
            log = None if log_dir is None else log_dir / "biot" / "examples" / f"{study}.log"
            failed = False
            if log is not None and log.is_file():
                failed = bool(ERROR_PATTERN.search(log.read_text(errors="replace")))
            out[study] = "failed" if failed else "pending"
    return out


#: Stages of the disk report, in pipeline order (``report``: figures, summary.md and
#: anything else at the top of the results directory).
DISK_STAGES = ("dem", "pore", "flow", "upscale", "richardson", "fit", "biot", "report")


def disk_usage(results_dir: str | os.PathLike) -> dict[str, Any]:
    """Bytes under the results directory per stage, per case and in all.

    A file linked twice (a kept flow field and its temp() original while a run is under
    way) counts once. ``flow_kept`` and ``flow_temporary`` break out the full Stokes
    fields kept by ``flow.keep_fields`` (``flow/fields_*``) and those still waiting for
    their upscaling (``flow/tmp/``); both are included in ``flow``.

    Returns
    -------
    dict
        ``{"total": int, "stages": {stage: int}, "cases": {case: int}, "flow_kept": int,
        "flow_temporary": int}``.
    """
    results = Path(results_dir)
    stages = dict.fromkeys(DISK_STAGES, 0)
    cases: dict[str, int] = {}
    kept = temporary = total = 0
    seen: set[tuple[int, int]] = set()
    if not results.is_dir():
        return {"total": 0, "stages": stages, "cases": cases, "flow_kept": 0,
                "flow_temporary": 0}
    for dirpath, _dirs, files in os.walk(results):
        rel = Path(dirpath).relative_to(results).parts
        for name in files:
            try:
                st = os.lstat(os.path.join(dirpath, name))
            except OSError:  # removed while we walk (a temp file of a running job)
                continue
            if (st.st_dev, st.st_ino) in seen:
                continue
            seen.add((st.st_dev, st.st_ino))
            size = int(st.st_size)
            total += size
            if not rel or rel[0] == "figures":
                stages["report"] += size
                continue
            if rel[0] == "biot":
                stages["biot"] += size
                continue
            cases[rel[0]] = cases.get(rel[0], 0) + size
            stage = rel[1] if len(rel) > 1 and rel[1] in stages else "report"
            stages[stage] += size
            if rel[1:2] == ("flow",):
                if rel[2:3] == ("tmp",):
                    temporary += size
                elif name.startswith("fields_"):
                    kept += size
    return {"total": total, "stages": stages, "cases": cases, "flow_kept": kept,
            "flow_temporary": temporary}


def format_disk(disk: dict[str, Any]) -> list[str]:
    """Lines of the disk report of :func:`disk_usage`."""
    from flowup.disk import human

    parts = []
    for stage, b in disk["stages"].items():
        text = f"{stage} {human(b)}"
        if stage == "flow" and (disk["flow_kept"] or disk["flow_temporary"]):
            text += (f" (kept full fields {human(disk['flow_kept'])}, temporary "
                     f"{human(disk['flow_temporary'])})")
        parts.append(text)
    out = [f"disk: {human(disk['total'])} in all; per stage: " + ", ".join(parts)]
    if disk["cases"]:
        out.append("disk per case: " + ", ".join(f"{c} {human(b)}"
                                                 for c, b in sorted(disk["cases"].items())))
    return out


def collect(
    results_dir: str | os.PathLike,
    config_path: str | os.PathLike | list[str | os.PathLike] | None = None,
    log_dir: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """Status of every case (from the config, plus any other case directory found).

    ``config_path`` may be a list: cases.yaml followed by overlays such as
    config/paper.yaml, layered as ``snakemake --configfile`` does (a ``run_cases`` key
    limits the cases expected)."""
    results = Path(results_dir)
    if config_path is None:
        paths: list[Path] = []
    elif isinstance(config_path, (list, tuple)):
        paths = [Path(p) for p in config_path]
    else:
        paths = [Path(config_path)]
    expected = _expected(paths)
    logs = Path(log_dir) if log_dir is not None else None
    found = sorted(
        p.name for p in results.iterdir()
        if p.is_dir() and p.name not in ("biot", "figures")
    ) if results.is_dir() else []
    cases = list(expected) + [c for c in found if c not in expected]
    statuses = [case_status(results, c, expected.get(c), logs) for c in cases]
    return {
        "results_dir": str(results),
        "config": " + ".join(map(str, paths)) if paths and paths[0].is_file() else None,
        "cases": {s.case: s.as_dict() for s in statuses},
        "biot_examples": biot_examples_status(results, logs),
        "summary": (results / "summary.md").is_file(),
        "disk": disk_usage(results),
    }


def _row(values: Iterable[str], widths: list[int]) -> str:
    return "  ".join(str(v).ljust(w) for v, w in zip(values, widths, strict=True)).rstrip()


def _richardson_text(c: dict[str, int]) -> str:
    if c["done"]:
        return "done"
    return "pending" if c["expected"] > 0 else "-"


def format_status(status: dict[str, Any]) -> str:
    """Plain-text table of :func:`collect`'s result."""
    head = ["case", "state", "snapshots", "geometries", "domains", "solves", "not conv.", "K",
            "table", "fit", "biot", "richardson"]
    rows = []
    for case, st in status["cases"].items():
        def t(key: str, st: dict[str, Any] = st) -> str:
            c = Count(st[key]["done"], st[key]["expected"], st[key]["failed"])
            return c.text() if key in ("snapshots", "geometries", "domains", "solves",
                                       "conductivities") else (
                "failed" if c.failed else ("done" if c.done else "-"))
        rows.append([case, st["state"], t("snapshots"), t("geometries"), t("domains"),
                     f"{st['solves']['done']}/"
                     f"{'?' if st['solves']['expected'] < 0 else st['solves']['expected']}",
                     str(len(st["not_converged"])), t("conductivities"), t("table"), t("fit"),
                     t("biot"), _richardson_text(st["richardson"])])
    widths = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head))]
    lines = [f"results: {status['results_dir']}"
             + (f"   (expected counts from {status['config']})" if status["config"] else
                "   (no config found: expected counts unknown)"),
             _row(head, widths), _row(["-" * w for w in widths], widths)]
    lines += [_row(r, widths) for r in rows]
    if not rows:
        lines.append("(no cases)")
    for case, st in status["cases"].items():
        if st["not_converged"]:
            lines.append(f"{case}: not converged: {', '.join(st['not_converged'])}")
        for item in st["failed"]:
            lines.append(f"{case}: failed: {item}")
    ex = status["biot_examples"]
    lines.append("biot examples: " + ", ".join(f"{k} {v}" for k, v in ex.items()))
    lines.append(f"summary.md: {'done' if status['summary'] else 'pending'}")
    if "disk" in status:
        lines += format_disk(status["disk"])
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="flowup status",
        description="Per case: counts of snapshots, geometries, Stokes solves (converged / "
        "not), conductivities, fits and Biot studies; done, failed or pending; disk use "
        "per stage.",
    )
    parser.add_argument("results", nargs="?", default="results", help="results directory")
    parser.add_argument("--config", action="append", default=None,
                        help="cases.yaml for the expected counts (default: RESULTS/config.yaml, "
                        "the merged config the last run wrote, else RESULTS/../config/"
                        "cases.yaml, else ./config/cases.yaml); repeat it for overlays, "
                        "as for snakemake --configfile: --config config/cases.yaml --config "
                        "config/paper.yaml")
    parser.add_argument("--logs", default=None, help="log directory (default: RESULTS/../logs)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    results = Path(args.results)
    if not results.is_dir():
        print(f"error: {results}: no such results directory", file=sys.stderr)
        return 1
    # the run's own merged config first (overlays and --config keys included), so that a
    # run with config/paper.yaml or run_cases is counted against what it was asked to do
    default = next((p for p in (results / "config.yaml",
                                results.resolve().parent / "config" / "cases.yaml",
                                Path("config") / "cases.yaml") if p.is_file()), None)
    config = [Path(p) for p in args.config] if args.config else default
    if args.config:
        missing = [str(p) for p in config if not p.is_file()]
        if missing:
            print(f"error: {', '.join(missing)}: config file not found", file=sys.stderr)
            return 1
    logs = Path(args.logs) if args.logs else results.resolve().parent / "logs"
    try:
        status = collect(results, config, logs)
    except Exception as exc:  # a broken config must not hide the results
        if args.config:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        status = collect(results, None, logs)
        status["config_error"] = str(exc)
    if args.json:
        print(json.dumps(status, indent=2))
    else:
        print(format_status(status))
        if "config_error" in status:
            print(f"note: config not used: {status['config_error']}")
    return 0


__all__ = ["CaseStatus", "Count", "collect", "disk_usage", "format_status", "main"]
