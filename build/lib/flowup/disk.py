"""Disk use of a run: bytes per artifact kind from the grid size and the sphere count.

The workflow checks, before a run starts (``onstart`` in workflow/rules/common.smk), that
the artifacts still missing fit into the free space of ``results/``, and stops with the
estimate, the free space and the keys that reduce it otherwise (top-level key
``disk_check``). :func:`planned_artifacts` lists every artifact a resolved config produces
(path relative to the results directory, kind, size units); :func:`estimate` sums the
models of :data:`SIZES` over the ones not on disk; :func:`check_free_space` words the
verdict. No file is touched here: the caller says which paths exist.

The per-unit bytes were measured on real artifacts (gzip + shuffle, so they depend on the
data; docs/artifacts.md, "Disk"): grids of 48^3, 96^3 and 200^3, the DEM at ~1 200 and
~12 000 spheres. The estimate is a planning figure (+-30 %), not a bound.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from flowup.config import (
    comparison_grid_n,
    conductivity_chain,
    kept_snapshots,
    richardson_grid_n,
    snapshots,
    solid_chain,
)


@dataclass(frozen=True)
class SizeModel:
    """Bytes of one artifact: ``fixed + per_unit * units``.

    ``unit`` says what ``units`` counts: ``"cell"`` (cells of the rule-I grid, N^3),
    ``"domain_cell"`` (cells of a padded flow domain, N^3 (1 + pad)), ``"plane_cell"``
    (N^2), ``"sphere"`` or ``"file"`` (fixed size only). ``per_unit`` is a number or, where
    the gzip ratio changes with the grid, measured ``((N, bytes per unit), ...)`` pairs,
    interpolated linearly in log N (constant outside the measured range).
    """

    unit: str
    per_unit: float | tuple[tuple[int, float], ...]
    fixed: float = 0.0
    stage: str = ""

    def rate(self, grid_n: int | None = None) -> float:
        """Bytes per unit on an N^3 grid."""
        if not isinstance(self.per_unit, tuple):
            return float(self.per_unit)
        pts = sorted(self.per_unit)
        if grid_n is None or grid_n <= pts[0][0]:
            return float(pts[0][1])
        for (n0, v0), (n1, v1) in zip(pts, pts[1:], strict=False):
            if grid_n <= n1:
                t = math.log(grid_n / n0) / math.log(n1 / n0)
                return float(v0 + t * (v1 - v0))
        return float(pts[-1][1])

    def bytes(self, units: float, grid_n: int | None = None) -> float:
        return self.fixed + self.rate(grid_n) * float(units)


#: Measured sizes per artifact kind (docs/artifacts.md, "Disk", has the measurements):
#: quick run (48^3, ~1 140 spheres), its Richardson grid (96^3) and paper-size artifacts
#: (200^3, ~11 600 spheres). Per-cell bytes: gzip'd bool masks and float64 fields.
SIZES: dict[str, SizeModel] = {
    "dem_restart": SizeModel("sphere", 520.0, 0.0, "dem"),
    "dem_snapshot": SizeModel("sphere", 29.0, 3.0e4, "dem"),
    "dem_packing": SizeModel("sphere", 80.0, 0.0, "dem"),
    "dem_text": SizeModel("file", 0.0, 3.0e4, "dem"),  # deck + LIGGGHTS log of a level
    "dem_removed": SizeModel("sphere", 29.0, 3.0e4, "dem"),
    "pore_solid": SizeModel("cell", ((48, 0.20), (96, 0.125), (200, 0.127)), 1.5e4, "pore"),
    "pore_fluid": SizeModel("domain_cell", ((48, 0.155), (96, 0.103), (200, 0.0875)), 1.5e4,
                            "pore"),
    "pore_viz": SizeModel("domain_cell", ((48, 0.22), (96, 0.12), (200, 0.12)), 2.0e3, "pore"),
    "stokes_summary": SizeModel("plane_cell", 8.4, 6.0e4, "flow"),
    "stokes_fields": SizeModel("domain_cell", ((48, 12.2), (96, 12.4), (200, 10.3)), 0.0,
                               "flow"),
    "flow_viz": SizeModel("domain_cell", ((48, 9.0), (96, 8.2), (200, 8.2)), 2.0e3, "flow"),
    "conductivity": SizeModel("file", 0.0, 4.6e4, "upscale"),
    "case_tail": SizeModel("file", 0.0, 1.0e6, "report"),  # fit, figures of a case
    "run_tail": SizeModel("file", 0.0, 1.0e7, "report"),  # biot, overview, summary
}


@dataclass(frozen=True)
class Planned:
    """One artifact a run produces: ``path`` relative to the results directory, its
    ``kind`` (a key of :data:`SIZES`), ``units``, ``transient`` (a temp() file that is
    deleted once its consumers ran) and the ``grid_n`` it was made on (voxel artifacts)."""

    path: str
    kind: str
    units: float
    transient: bool = False
    grid_n: int | None = None


@dataclass(frozen=True)
class DiskEstimate:
    """Bytes a run still writes.

    Attributes
    ----------
    permanent : float
        Bytes of the artifacts that stay.
    transient : float
        Bytes of temp() fields alive at once at most (see :func:`estimate`).
    by_stage : dict of str to float
        Permanent bytes per stage.
    by_kind : dict of str to float
        Permanent bytes per artifact kind.
    n_artifacts : int
        Artifacts counted (missing ones only).
    """

    permanent: float
    transient: float
    by_stage: dict[str, float] = field(default_factory=dict)
    by_kind: dict[str, float] = field(default_factory=dict)
    n_artifacts: int = 0

    @property
    def required(self) -> float:
        """Bytes needed free: permanent plus the transient peak."""
        return self.permanent + self.transient


def expected_spheres(dem: Mapping[str, Any]) -> float:
    """Spheres of a generated packing: ``(1 - initial_porosity) L^3 / E[V]``, with the
    radii log-uniform between ``rmin`` and ``rmax`` (times ``radius_scale``).

    Parameters
    ----------
    dem : mapping
        Resolved ``dem`` section (``box_length`` m, ``rmin``, ``rmax`` m, ``radius_scale``,
        ``initial_porosity``).
    """
    s = float(dem.get("radius_scale", 1.0))
    rmin, rmax = float(dem["rmin"]) * s, float(dem["rmax"]) * s
    q = rmax / rmin
    # r = rmin q^beta, beta ~ U(0, 1): E[r^3] = rmin^3 (q^3 - 1) / (3 ln q)
    mean_r3 = rmin**3 * (q**3 - 1.0) / (3.0 * math.log(q)) if q > 1 else rmin**3
    volume = float(dem["box_length"]) ** 3
    return (1.0 - float(dem["initial_porosity"])) * volume / (4.0 / 3.0 * math.pi * mean_r3)


def _solid(root: str, snap: str, n: int, viewable: Mapping[str, bool]) -> list[Planned]:
    """The rule-I grid of a snapshot on an n^3 grid (and its ParaView sidecar)."""
    out = [Planned(f"{root}/pore/solid_{snap}.h5", "pore_solid", n**3, grid_n=n)]
    if viewable.get("pore", True):
        out.append(Planned(f"{root}/pore/solid_{snap}.viz.h5", "pore_viz", n**3, grid_n=n))
    return out


def _chain(case: Mapping[str, Any], root: str, snaps: Iterable[str], n: int,
           keep: Iterable[str], viewable: Mapping[str, bool],
           solid: bool = True) -> list[Planned]:
    """pore -> flow -> upscale artifacts of some snapshots on an n^3 grid (``solid``:
    with the rule-I grids)."""
    pad = float(case["pore"]["pad"])
    domain, plane = n**3 * (1.0 + pad), float(n * n)
    axes = list(case["flow"]["axes"])
    keep = set(keep)
    out: list[Planned] = []
    for snap in snaps:
        if solid:
            out += _solid(root, snap, n, viewable)
        for a in axes:
            out.append(Planned(f"{root}/pore/fluid_{snap}_{a}.h5", "pore_fluid", domain, grid_n=n))
            if viewable.get("pore", True):
                out.append(Planned(f"{root}/pore/fluid_{snap}_{a}.viz.h5", "pore_viz", domain,
                                   grid_n=n))
            out.append(Planned(f"{root}/flow/stokes_{snap}_{a}.h5", "stokes_summary", plane,
                               grid_n=n))
            out.append(Planned(f"{root}/flow/tmp/fields_{snap}_{a}.h5", "stokes_fields",
                               domain, transient=True, grid_n=n))
            if snap in keep:
                # a hard link to the temp() file: its bytes stay
                out.append(Planned(f"{root}/flow/fields_{snap}_{a}.h5", "stokes_fields",
                                   domain, grid_n=n))
                if viewable.get("flow", True):
                    out.append(Planned(f"{root}/flow/fields_{snap}_{a}.viz.h5", "flow_viz",
                                       domain, grid_n=n))
        out.append(Planned(f"{root}/upscale/K_{snap}.h5", "conductivity", 1))
    return out


def _comparison(case: Mapping[str, Any], name: str,
                viewable: Mapping[str, bool]) -> list[Planned]:
    """The conventions comparison's own chains: what the main or the Richardson chain
    already makes is reused by the workflow (flowup.config.solid_chain,
    conductivity_chain), so it is not counted twice."""
    snaps, out = case["comparison"]["snapshots"], []
    if not snaps:
        return out
    c, n = dict(case), comparison_grid_n(dict(case))
    for snap in snaps:
        if solid_chain(c, n, snap).startswith("comparison/"):
            out += _solid(f"{name}/comparison/n{n}", snap, n, viewable)
    for conv in case["comparison"]["conventions"]:
        own = [s for s in snaps if conductivity_chain(c, conv, n, s).startswith("comparison/")]
        out += _chain(case, f"{name}/comparison/{conv}/n{n}", own, n, (), viewable,
                      solid=False)
    return out


def planned_artifacts(cases: Mapping[str, Mapping[str, Any]],
                      viewable: Mapping[str, bool]) -> list[Planned]:
    """Every artifact the workflow writes for resolved ``cases``.

    Parameters
    ----------
    cases : mapping
        Output of :func:`flowup.config.resolve_cases`.
    viewable : mapping
        Output of :func:`flowup.config.viewable`.

    Returns
    -------
    list of Planned
        Paths relative to the results directory.
    """
    out: list[Planned] = []
    for name, case in cases.items():
        snaps = [s.snap for s in snapshots(case, dict(cases))]
        if case["kind"] == "dem":
            n_sph = expected_spheres(case["dem"])
            out.append(Planned(f"{name}/dem/packing.data", "dem_packing", n_sph))
            for level in range(len(case["dem"]["loads_kpa"]) + 1):
                nn = f"{level:02d}"
                out.append(Planned(f"{name}/dem/level_{nn}.restart", "dem_restart", n_sph))
                out.append(Planned(f"{name}/dem/snap_{nn}.h5", "dem_snapshot", n_sph))
                out.append(Planned(f"{name}/dem/liggghts_{nn}.log", "dem_text", 1))
        else:
            n_sph = expected_spheres(cases[case["parent"]]["dem"])
            for snap in snaps:
                out.append(Planned(f"{name}/dem/snap_{snap}.h5", "dem_removed", n_sph))
        n = int(case["pore"]["grid_n"])
        out += _chain(case, name, snaps, n, kept_snapshots(case, dict(cases)), viewable)
        rich = case["richardson"]["snapshots"]
        if rich:
            fine = richardson_grid_n(dict(case))
            out += _chain(case, f"{name}/richardson/n{fine}", rich, fine, (), viewable)
        out += _comparison(case, name, viewable)
        out.append(Planned(f"{name}/fit/table.h5", "case_tail", 1))
    out.append(Planned("summary.md", "run_tail", 1))
    return out


def estimate(planned: Iterable[Planned], existing: Iterable[str] = (),
             concurrent_solves: int = 6) -> DiskEstimate:
    """Bytes the missing artifacts of a run take.

    Parameters
    ----------
    planned : iterable of Planned
        From :func:`planned_artifacts`.
    existing : iterable of str
        Paths (as in ``planned``) already on disk; they count nothing.
    concurrent_solves : int
        temp() full fields alive at once at most: the upscaling of a snapshot runs (at a
        higher priority) as soon as its solves are done, and the fields go then; 6 = two
        snapshots of three axes. The largest missing fields count.

    Returns
    -------
    DiskEstimate
    """
    have = set(existing)
    by_stage: dict[str, float] = {}
    by_kind: dict[str, float] = {}
    transient: list[float] = []
    permanent = 0.0
    n = 0
    for p in planned:
        if p.path in have:
            continue
        model = SIZES[p.kind]
        b = model.bytes(p.units, p.grid_n)
        n += 1
        if p.transient:
            transient.append(b)
            continue
        permanent += b
        by_stage[model.stage] = by_stage.get(model.stage, 0.0) + b
        by_kind[p.kind] = by_kind.get(p.kind, 0.0) + b
    peak = sum(sorted(transient, reverse=True)[: max(int(concurrent_solves), 0)])
    return DiskEstimate(permanent=permanent, transient=peak, by_stage=by_stage,
                        by_kind=by_kind, n_artifacts=n)


def human(nbytes: float) -> str:
    """``1.23 GB`` style (powers of 1000)."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(nbytes) >= scale:
            return f"{nbytes / scale:.2f} {unit}"
    return f"{nbytes:.0f} B"


def check_free_space(est: DiskEstimate, free: float, where: str = "results/") -> str | None:
    """The message that stops a run whose estimate exceeds ``free`` bytes, else None.

    The message gives the estimate (per stage), the free space and the keys that reduce
    the estimate.
    """
    if est.required <= free:
        return None
    stages = ", ".join(f"{s} {human(b)}" for s, b in sorted(est.by_stage.items(),
                                                            key=lambda kv: -kv[1]))
    kinds = est.by_kind
    hints = []
    if kinds.get("stokes_fields") or kinds.get("flow_viz"):
        kept = kinds.get("stokes_fields", 0.0) + kinds.get("flow_viz", 0.0)
        hints.append(f"fewer snapshots in flow.keep_fields (kept full fields: {human(kept)})")
    if kinds.get("flow_viz") or kinds.get("pore_viz"):
        hints.append("viewable: {flow: false, pore: false} (ParaView sidecars: "
                     f"{human(kinds.get('flow_viz', 0.0) + kinds.get('pore_viz', 0.0))})")
    hints.append("fewer richardson.snapshots, cases or loads_kpa, or a smaller grid_n")
    return (f"not enough disk space for this run: it still writes about {human(est.permanent)}"
            f" ({stages}) plus up to {human(est.transient)} of temporary flow fields, "
            f"{human(est.required)} in all, but {where} has {human(free)} free. To reduce "
            f"it: {'; '.join(hints)}. To run anyway: --config disk_check=False.")
