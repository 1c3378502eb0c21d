"""From files to figures and summary: what the ``report_*`` workflow scripts call.

Each ``make_*`` function reads its inputs with the readers of the stages that wrote them
(:mod:`flowup.report.data`), draws or writes its outputs and returns the written paths, so
the Snakemake scripts stay thin adapters.  A missing or unreadable input raises naming the
file: no figure or summary is written from part of its inputs.
"""

from __future__ import annotations

import logging
import os
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flowup.biot.io import read_metrics, read_result
from flowup.fit.carman_kozeny import CKFit
from flowup.fit.io import read_fit
from flowup.io import ArtifactError, write_atomic
from flowup.report import figures as F
from flowup.report.data import paper_fit, read_case_fit, read_case_table, read_solves
from flowup.report.paper import PaperReference, load_reference
from flowup.report.summary import build_summary
from flowup.upscale.io import read_comparison_table, read_richardson_table

log = logging.getLogger("flowup.report")

PathLike = str | os.PathLike


def _paper(paper: PaperReference | PathLike | None) -> PaperReference:
    if isinstance(paper, PaperReference):
        return paper
    return load_reference(paper)


def _logged(paths: Sequence[Path], what: str) -> list[Path]:
    for p in paths:
        log.info("wrote %s (%s)", p, what)
    return list(paths)


def _stem(path: PathLike) -> Path:
    p = Path(path)
    return p.with_suffix("") if p.suffix.lower() in (".png", ".pdf") else p


def make_case_figures(
    table_path: PathLike,
    case: str,
    out: Mapping[str, PathLike],
    viscosity: float = 1.0,
    paper: PaperReference | PathLike | None = None,
) -> list[Path]:
    """Load-porosity, load-K and porosity-K of one case.

    ``out`` maps ``"load_porosity"``, ``"load_K"``, ``"porosity_K"`` to the PNG (or stem)
    of each figure; the PDF is written beside it.
    """
    table = read_case_table(table_path, viscosity=viscosity)
    ref = _paper(paper).case_table(case)
    ref = None if ref.empty else ref
    written: list[Path] = []
    for key, fn in (("load_porosity", F.plot_load_porosity), ("load_K", F.plot_load_K),
                    ("porosity_K", F.plot_porosity_K)):
        if key in out:
            written += _logged(fn(table, case, _stem(out[key]), ref), f"{case} {key}")
    return written


def make_overview(
    table_paths: Mapping[str, PathLike],
    out: PathLike,
    viscosity: Mapping[str, float] | float = 1.0,
    paper: PaperReference | PathLike | None = None,
) -> list[Path]:
    """All cases on one figure (paper Fig. 7)."""
    ref = _paper(paper)
    tables, refs = {}, {}
    for case, path in table_paths.items():
        mu = viscosity[case] if isinstance(viscosity, Mapping) else viscosity
        tables[case] = read_case_table(path, viscosity=mu)
        if ref.has_case(case):
            refs[case] = ref.case_table(case)
    return _logged(F.plot_overview(tables, _stem(out), refs), "overview")


def make_removal_figure(
    table_path: PathLike,
    parent_table_path: PathLike | None,
    case: str,
    parent: str,
    out: PathLike,
    viscosity: float = 1.0,
    paper: PaperReference | PathLike | None = None,
) -> list[Path]:
    """Removal sets of a derived case beside its parent's snapshots (paper Fig. 12)."""
    ref = _paper(paper)
    table = read_case_table(table_path, viscosity=viscosity)
    parent_table = (read_case_table(parent_table_path, viscosity=viscosity)
                    if parent_table_path else None)
    pc = ref.case_table(case)
    pp = ref.case_table(parent)
    return _logged(
        F.plot_removal(table, parent_table, case, parent, _stem(out),
                       None if pc.empty else pc, None if pp.empty else pp),
        f"{case} removal",
    )


def _paper_fit(ref: PaperReference, case: str) -> dict[str, float] | None:
    if ref.ck.empty or case not in ref.ck.index:
        return None
    return {k: float(v) for k, v in ref.ck.loc[case].items()}


def fit_extra_points(
    fit: CKFit, table: pd.DataFrame, parent_table: pd.DataFrame | None
) -> pd.DataFrame | None:
    """Parent rows fitted together with a derived case (as the paper's D.r fit).

    Used when the fit's point count ``n`` exceeds the case's usable rows and the parent's
    loading snapshots at the case's loads make up the difference.
    """
    if parent_table is None:
        return None
    usable = int(table["converged"].astype(bool).sum())
    if fit.raw.n <= usable:
        return None
    loads = set(table["load_kpa"])
    par = parent_table[(parent_table["branch"] == "L") & parent_table["load_kpa"].isin(loads)
                       & (parent_table["removal_set"] == 0)]
    return par if len(par) == fit.raw.n - usable else None


def make_ck_figure(
    table_path: PathLike,
    fit_path: PathLike,
    case: str,
    out: PathLike,
    viscosity: float = 1.0,
    paper: PaperReference | PathLike | None = None,
    parent_table_path: PathLike | None = None,
) -> list[Path]:
    """Carman-Kozeny fits with data and 95 % band (paper Fig. 15)."""
    ref = _paper(paper)
    table = read_case_table(table_path, viscosity=viscosity)
    fit = read_case_fit(fit_path, viscosity=viscosity)
    parent = (read_case_table(parent_table_path, viscosity=viscosity)
              if parent_table_path else None)
    extra = fit_extra_points(fit, table, parent)
    return _logged(
        F.plot_ck_fit(table, fit, case, _stem(out), _paper_fit(ref, case), extra),
        f"{case} Carman-Kozeny",
    )


def make_biot_profiles(h5_path: PathLike, study: str, out: PathLike) -> list[Path]:
    """u, p, eta, kappa at t = 0.2, 3, 5 s of one study (paper Fig. 16)."""
    return _logged(F.plot_biot_profiles(read_result(h5_path), study, _stem(out)),
                   f"biot {study}")


def make_biot_comparison(
    h5_paths: Mapping[str, PathLike], out: PathLike, t: float = 3.0, title: str = ""
) -> list[Path]:
    """Several studies at one time (paper Fig. 17; stiffness variants; cases)."""
    profiles = {label: read_result(p) for label, p in h5_paths.items()}
    return _logged(F.plot_biot_compare(profiles, _stem(out), t, title), title or "biot")


def flow_slice_data(stokes_path: PathLike, label: str = "") -> dict[str, Any]:
    """The mid-plane of a Stokes summary (or full artifact) that
    :func:`figures.plot_flow_slices` draws: normal to ``(axis + 2) % 3``, through the
    flow direction (read by :func:`flowup.flow.io.read_stokes_summary`)."""
    from flowup.flow.io import read_stokes_summary

    summary = read_stokes_summary(stokes_path)
    normal = (summary.axis + 2) % 3
    if normal not in summary.slices:
        raise ArtifactError(f"{stokes_path}: no mid-plane normal to {'xyz'[normal]}")
    sl = summary.slices[normal]
    out = {"fluid": sl.fluid, "speed": sl.speed, "axis": summary.axis, "normal": normal,
           "index": sl.index, "voxel_size": summary.voxel_size, "label": label}
    if "origin" in summary.attrs:
        out["origin"] = np.asarray(summary.attrs["origin"], dtype=float).reshape(3)
    return out


def make_flow_figure(
    stokes_paths: Mapping[str, PathLike], out: PathLike, title: str = ""
) -> list[Path]:
    """Velocity magnitude on mid-planes, one panel per solve (paper Fig. 5)."""
    slices = [flow_slice_data(p, label) for label, p in stokes_paths.items()]
    return _logged(F.plot_flow_slices(slices, _stem(out), title), title or "flow slices")


def make_assembly_figure(snapshot_path: PathLike, out: PathLike, case: str = "") -> list[Path]:
    """Sections of a DEM snapshot's spheres by mid-planes (read by
    :func:`flowup.dem.snapshot.read_snapshot`)."""
    from flowup.dem import snapshot as dem_snapshot

    snap = dem_snapshot.read_snapshot(snapshot_path)
    bits = [f"({case})" if case else "", f"{len(snap.radii)} spheres",
            f"{snap.load_kpa:g} kPa {snap.attrs.get('branch', '')}".strip()]
    return _logged(F.plot_assembly(np.asarray(snap.positions, dtype=float),
                                   np.asarray(snap.radii, dtype=float), snap.box_lo,
                                   snap.box_hi, _stem(out), ", ".join(b for b in bits if b)),
                   f"{case} assembly")


def versions() -> dict[str, str]:
    """Versions of flowup and the libraries behind the numbers."""
    import importlib.metadata as md

    import flowup

    out = {"flowup": flowup.__version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "pandas", "h5py", "matplotlib", "pyamg", "snakemake"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            continue
    return out


def _write_atomic(path: Path, text: str) -> None:
    """Write under a temporary name and rename: a failure leaves no partial file."""
    write_atomic(path, lambda tmp: tmp.write_text(text))


def make_summary(
    table_paths: Mapping[str, PathLike],
    fit_paths: Mapping[str, PathLike],
    out_md: PathLike,
    out_html: PathLike | None = None,
    biot_example_paths: Mapping[str, PathLike] | None = None,
    biot_case_paths: Mapping[str, PathLike] | None = None,
    stokes_paths: Mapping[tuple[str, str, str], PathLike] | None = None,
    viscosity: Mapping[str, float] | float = 1.0,
    paper: PaperReference | PathLike | None = None,
    provenance: Mapping[str, Any] | None = None,
    figures: Sequence[str] = (),
    richardson_paths: Mapping[str, PathLike] | None = None,
    comparison_paths: Mapping[str, PathLike] | None = None,
) -> list[Path]:
    """Write ``summary.md`` (and ``summary.html``) from its declared inputs.

    ``stokes_paths``: ``(case, snap, axis)`` -> ``results/{case}/flow/stokes_{snap}_{axis}.h5``
    (the solves checked for convergence); ``richardson_paths``: case ->
    ``results/{case}/richardson/estimate.csv``; ``comparison_paths``: case ->
    ``results/{case}/comparison/table.csv``.

    Raises
    ------
    flowup.io.ArtifactError, flowup.fit.io.TableError
        Naming the file, when an input is missing or unreadable (nothing is written).
    """
    ref = _paper(paper)

    def mu(case: str) -> float:
        return viscosity.get(case, 1.0) if isinstance(viscosity, Mapping) else viscosity

    tables = {c: read_case_table(p, mu(c)) for c, p in table_paths.items()}
    arts = {c: read_fit(p) for c, p in fit_paths.items()}
    fits = {c: paper_fit(a, mu(c)) for c, a in arts.items()}
    mean_of = {c: a.fits.mean_of for c, a in arts.items()}
    ex = (None if biot_example_paths is None else
          {s: read_metrics(p) for s, p in biot_example_paths.items()})
    cases = {s: read_metrics(p) for s, p in (biot_case_paths or {}).items()}
    solves = read_solves(stokes_paths) if stokes_paths is not None else None
    prov = {**versions(), **dict(provenance or {})}
    rich = {c: read_richardson_table(p) for c, p in (richardson_paths or {}).items()}
    comp = {c: read_comparison_table(p) for c, p in (comparison_paths or {}).items()}
    doc = build_summary(tables, fits, ref, ex, cases, solves, prov, figures, rich, comp,
                        mean_of)
    out_md = Path(out_md)
    out_md.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(out_md, doc.to_markdown())
    written = [out_md]
    if out_html is not None:
        _write_atomic(Path(out_html), doc.to_html())
        written.append(Path(out_html))
    return _logged(written, "summary")
