"""Configuration: schema validation, case resolution and cross-field checks.

``config/cases.yaml`` is validated against ``workflow/schemas/config.schema.yaml`` and then
resolved into one flat dictionary per case (``{"dem": {...}, "pore": {...}, ...}``) with the
precedence schema default < profile < ``defaults`` < ``base`` chain < the case's own entry.
Every error names the case and the key and says what is allowed, before any job runs.

``conventions`` (:data:`CONVENTIONS`) is resolved with the same precedence (a profile may
set it); it then fills each stage key it governs (``pore.cleanup``, ``flow.wall``,
``upscale.formula``) that is still ``null`` after the merge, so a stage key given anywhere
in the chain overrides it. ``case["conventions"]`` is the label of the resulting
combination (:func:`conventions_label`).
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from flowup.data import schema_path

SECTIONS = ("dem", "pore", "flow", "upscale", "fit", "richardson", "comparison")
#: per-case sections chosen per case (only from `defaults`, not through base/derived_from)
PER_CASE_SECTIONS = ("richardson", "comparison")

#: the stage keys each convention sets (``conventions`` key; docs/upscale.md)
CONVENTIONS: dict[str, dict[tuple[str, str], str]] = {
    "as-printed": {
        ("pore", "cleanup"): "none",
        ("flow", "wall"): "corner_zero",
        ("upscale", "formula"): "eq19",
    },
    "hybge-flow3d": {
        ("pore", "cleanup"): "hybge-flow3d",
        ("flow", "wall"): "reflect",
        ("upscale", "formula"): "hybge-flow3d",
    },
}
DEFAULT_CONVENTIONS = "as-printed"
#: the schema shipped as package data (``workflow/schemas/`` is a symlink to its directory)
SCHEMA_PATH = schema_path()
NAME_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_.-]{0,31}$")
AXES = ("x", "y", "z")


class ConfigError(ValueError):
    """Invalid configuration; the message names the case and the key."""


@dataclass(frozen=True)
class SnapshotInfo:
    """Which geometry the pore/flow stages work on: the id, level, load and branch of one
    snapshot of a case (no spheres; those are in :class:`flowup.dem.snapshot.Snapshot`).

    Attributes
    ----------
    snap : str
        File id: ``"NN"`` (DEM level, 1-based) or ``"NNrS"`` (removal set S of level NN).
    level : int
        DEM level index (1-based; 0 is the hydrostatic preparation state).
    load_kpa : float
        Target vertical stress of the level, kPa.
    branch : str
        ``"L"`` (loading) or ``"U"`` (unloading).
    removal_set : int
        0 for plain snapshots, else the index of the nested removal set (1-based).
    """

    snap: str
    level: int
    load_kpa: float
    branch: str
    removal_set: int = 0


def load_schema(path: str | Path | None = None) -> dict[str, Any]:
    with open(path or SCHEMA_PATH) as fh:
        return yaml.safe_load(fh)


def _where(path: list[Any]) -> str:
    """'case D.r, key removal.porosity_targets[2]' from a jsonschema path."""
    parts = [str(p) for p in path]
    if len(parts) >= 2 and parts[0] == "cases":
        key = _join(parts[2:])
        return f"case {parts[1]!r}, key {key!r}" if key else f"case {parts[1]!r}"
    if len(parts) >= 2 and parts[0] == "profiles":
        key = _join(parts[2:])
        return f"profile {parts[1]!r}" + (f", key {key!r}" if key else "")
    return f"key {_join(parts)!r}" if parts else "top level"


def _join(parts: list[str]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if p.isdigit() else (f".{p}" if out else p)
    return out


def _allowed_keys(schema: dict[str, Any], subschema: dict[str, Any]) -> list[str]:
    if "$ref" in subschema:
        ref = subschema["$ref"].split("/")[-1]
        subschema = schema["$defs"][ref]
    return sorted(subschema.get("properties", {}))


def validate(config: dict[str, Any], schema: dict[str, Any] | None = None) -> None:
    """Validate ``config`` against the JSON schema; raise :class:`ConfigError`.

    All violations are reported at once, each naming the case/profile and the key, with
    the allowed keys or values.
    """
    import jsonschema

    schema = schema or load_schema()
    validator = jsonschema.Draft202012Validator(schema)
    messages = []
    for err in sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path)):
        where = _where(list(err.absolute_path))
        if err.validator == "additionalProperties":
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            allowed = ", ".join(sorted(err.schema.get("properties", {}))) or "(none)"
            for key in extra:
                messages.append(f"{where}: unknown key {key!r}; allowed keys: {allowed}")
        elif "propertyNames" in err.schema_path:
            kind = "case" if list(err.absolute_path)[:1] == ["cases"] else "profile"
            messages.append(
                f"{kind} name {err.instance!r} is not allowed: use letters, digits, '_', "
                "'.', '-', starting with a letter, at most 32 characters"
            )
        elif err.validator == "pattern":
            messages.append(f"{where}: {err.instance!r} does not match the safe pattern")
        elif err.validator == "enum":
            messages.append(f"{where}: {err.instance!r} is not one of {err.validator_value}")
        elif err.validator == "required":
            messages.append(f"{where}: {err.message}")
        else:
            messages.append(f"{where}: {err.message}")
    if messages:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(messages))


def _section_defaults(schema: dict[str, Any], section: str) -> dict[str, Any]:
    props = schema["$defs"][section].get("properties", {})
    return {k: copy.deepcopy(v["default"]) for k, v in props.items() if "default" in v}


def _merge(base: dict[str, Any], over: dict[str, Any] | None) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in (over or {}).items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def resolve_cases(config: dict[str, Any], schema: dict[str, Any] | None = None) -> dict[str, dict]:
    """Validate and resolve every case.

    Returns
    -------
    dict
        ``{case: {"name", "kind" ("dem" | "derived"), "parent", "dem", "pore", "flow",
        "upscale", "fit", "richardson", "removal"}}``; ``parent`` is the case whose DEM snapshots a
        derived case uses (``None`` for DEM cases).
    """
    schema = schema or load_schema()
    validate(config, schema)
    profiles = config["profiles"]
    profile_name = config["profile"]
    if profile_name not in profiles:
        raise ConfigError(
            f"key 'profile': {profile_name!r} is not a profile; defined: {sorted(profiles)}"
        )
    profile = profiles[profile_name]
    start = {s: _section_defaults(schema, s) for s in SECTIONS}
    start["dem"]["box_length"] = profile["box_length"]
    start["pore"]["grid_n"] = profile["grid_n"]
    start["comparison"]["grid_n"] = profile.get("comparison_grid_n")
    defaults = dict(config.get("defaults") or {})
    start_conventions = defaults.pop("conventions", profile.get("conventions",
                                                             DEFAULT_CONVENTIONS))
    start = _merge(start, defaults)
    cases = config["cases"]

    resolved: dict[str, dict] = {}

    def resolve(name: str, chain: tuple[str, ...]) -> dict:
        if name in resolved:
            return resolved[name]
        entry = cases[name]
        for link in ("base", "derived_from"):
            target = entry.get(link)
            if target is not None and target not in cases:
                raise ConfigError(
                    f"case {name!r}, key {link!r}: {target!r} is not a case; defined: "
                    f"{sorted(cases)}"
                )
            if target in chain or target == name:
                raise ConfigError(f"case {name!r}, key {link!r}: cycle {' -> '.join(chain)}")
        if "base" in entry and "derived_from" in entry:
            raise ConfigError(f"case {name!r}: give either 'base' or 'derived_from', not both")
        parent_name = entry.get("base") or entry.get("derived_from")
        parent = resolve(parent_name, (*chain, name)) if parent_name else None
        base_sections = {s: parent[s] for s in SECTIONS} if parent else start
        out: dict[str, Any] = {s: _merge(base_sections[s], entry.get(s)) for s in SECTIONS}
        # resolution and convention studies are chosen per case: not inherited through
        # base / derived_from
        for sec in PER_CASE_SECTIONS:
            out[sec] = _merge(start[sec], entry.get(sec))
        out["conventions_key"] = entry.get(
            "conventions", parent["conventions_key"] if parent else start_conventions
        )
        # so are the kept full flow fields (snapshot ids differ between a case and its
        # derived cases)
        out["flow"]["keep_fields"] = (entry.get("flow") or {}).get(
            "keep_fields", start["flow"]["keep_fields"])
        out["name"] = name
        out["description"] = entry.get("description", "")
        if "derived_from" in entry:
            if parent["kind"] != "dem":
                raise ConfigError(
                    f"case {name!r}, key 'derived_from': {parent_name!r} is itself derived; "
                    "name a case that runs the DEM"
                )
            if "removal" not in entry:
                raise ConfigError(f"case {name!r}: a derived case needs 'removal'")
            out["kind"] = "derived"
            out["parent"] = parent_name
            out["removal"] = _merge({"seed": 11}, entry["removal"])
        else:
            if "removal" in entry:
                raise ConfigError(f"case {name!r}, key 'removal': only for derived cases")
            out["kind"] = "dem"
            out["parent"] = None
            out["removal"] = None
        check_case(out, parent)
        resolved[name] = out
        return out

    for case_name in cases:
        resolve(case_name, ())
    # the stage keys governed by `conventions` are filled only now, so that a base case's
    # *unset* key does not reach its children as if it had been given
    out = {n: apply_conventions(resolved[n]) for n in cases}
    ratio_floor = float(schema["$defs"]["richardson"]["properties"]["ratio"]["minimum"])
    for case in out.values():
        check_boundary(case)
        check_richardson(case, out, ratio_floor)
        check_comparison(case, out)
        check_keep_fields(case, out)
    return select_cases(out, config.get("run_cases"))


def select_cases(cases: dict[str, dict], names: list[str] | None) -> dict[str, dict]:
    """The resolved cases to run: ``names`` (top-level key ``run_cases``) plus the DEM cases
    whose snapshots their derived cases use, in the order of ``cases``; all when ``None``.

    >>> cases = {"A": {"parent": None}, "C": {"parent": None}, "D.r": {"parent": "A"}}
    >>> list(select_cases(cases, ["D.r", "C"]))
    ['A', 'C', 'D.r']
    """
    if names is None:
        return cases
    unknown = [n for n in names if n not in cases]
    if unknown:
        raise ConfigError(
            f"key 'run_cases': {unknown} {'is' if len(unknown) == 1 else 'are'} not a case; "
            f"defined: {sorted(cases)}"
        )
    keep = set(names) | {cases[n]["parent"] for n in names if cases[n]["parent"]}
    return {n: c for n, c in cases.items() if n in keep}


def apply_conventions(case: dict[str, Any]) -> dict[str, Any]:
    """A copy of a resolved case with the null stage keys filled from its ``conventions``
    and ``case["conventions"]`` set to :func:`conventions_label`."""
    out = copy.deepcopy(case)
    key = out.pop("conventions_key")
    for (section, name), value in CONVENTIONS[key].items():
        if out[section].get(name) is None:
            out[section][name] = value
    out["conventions"] = conventions_label(out)
    return out


def conventions_label(case: dict[str, Any]) -> str:
    """Name of the convention a resolved case's stage keys amount to: ``"as-printed"``,
    ``"hybge-flow3d"``, or ``"mixed(cleanup=..., wall=..., formula=...)"``."""
    for name, keys in CONVENTIONS.items():
        if all(case[sec].get(k) == v for (sec, k), v in keys.items()):
            return name
    parts = [f"{k}={case[sec].get(k)}" for (sec, k) in CONVENTIONS[DEFAULT_CONVENTIONS]]
    return f"mixed({', '.join(parts)})"


def with_conventions(case: dict[str, Any], conventions: str,
                     grid_n: int | None = None) -> dict[str, Any]:
    """A resolved case under another convention (its stage keys replaced) and optionally
    another grid: the configuration of one column of the ``comparison`` study."""
    if conventions not in CONVENTIONS:
        raise ConfigError(f"unknown conventions {conventions!r}; choose from {sorted(CONVENTIONS)}")
    out = copy.deepcopy(case)
    for (section, name), value in CONVENTIONS[conventions].items():
        out[section][name] = value
    if grid_n is not None:
        out["pore"]["grid_n"] = int(grid_n)
    out["conventions"] = conventions_label(out)
    return out


def comparison_grid_n(case: dict[str, Any]) -> int:
    """Cells per side of a case's convention comparison."""
    g = case["comparison"]["grid_n"]
    return int(case["pore"]["grid_n"] if g is None else g)


def check_comparison(case: dict[str, Any], cases: dict[str, dict]) -> None:
    """The comparison snapshots must be snapshots of the case."""
    known = [s.snap for s in snapshots(case, cases)]
    for snap in case["comparison"]["snapshots"]:
        if snap not in known:
            raise ConfigError(
                f"case {case['name']!r}, key 'comparison.snapshots': {snap!r} is not a "
                f"snapshot of this case; it has {known}"
            )


def check_boundary(case: dict[str, Any]) -> None:
    """``flow.boundary: cutcell`` returns superficial face velocities on its own pressure
    mask, which only the eq19 upscaling (volume means) reads consistently."""
    if case["flow"]["boundary"] != "cutcell":
        return
    where = f"case {case['name']!r}, key "
    if case["upscale"]["formula"] != "eq19":
        raise ConfigError(where + "'flow.boundary': cutcell needs upscale.formula eq19 "
                          f"(got {case['upscale']['formula']!r}): the hybge-flow3d formula "
                          "averages interstitial face velocities over the rule-I mask")
    if case["comparison"]["snapshots"]:
        raise ConfigError(where + "'comparison.snapshots': the conventions comparison "
                          "includes the hybge-flow3d formula, which flow.boundary: cutcell "
                          "does not support")


def richardson_grid_n(case: dict[str, Any]) -> int:
    """Cells per side of the fine grid of a case's Richardson study: ``richardson.grid_n``
    when set, else ``round(pore.grid_n * richardson.ratio)``.

    >>> richardson_grid_n({"pore": {"grid_n": 126}, "richardson": {"ratio": 2.0}})
    252
    >>> richardson_grid_n({"pore": {"grid_n": 126}, "richardson": {"ratio": 2.0, "grid_n": 200}})
    200
    """
    fine = case["richardson"].get("grid_n")
    if fine is not None:
        return int(fine)
    return int(round(case["pore"]["grid_n"] * case["richardson"]["ratio"]))


def solid_chain(case: dict[str, Any], grid_n: int, snap: str) -> str:
    """Path prefix (under ``results/<case>/``) of the chain whose rule-I grid of ``snap`` on
    ``grid_n`` cells the conventions comparison uses.

    No convention changes the voxels, so the grid of the main chain (``""``) or of the
    Richardson fine grid (``"richardson/n<N>/"``) serves when it has that ``grid_n``;
    otherwise the comparison makes its own (``"comparison/n<N>/"``).

    Parameters
    ----------
    case : dict
        A resolved case (keys ``pore.grid_n``, ``richardson.snapshots``, ``.ratio``).
    grid_n : int
        Cells per side of the grid wanted.
    snap : str
        Snapshot id (``"01"``, ``"03r2"``).

    Returns
    -------
    str
        ``""``, ``"richardson/n<N>/"`` or ``"comparison/n<N>/"``.

    Examples
    --------
    >>> case = {"pore": {"grid_n": 48}, "richardson": {"snapshots": ["01"], "ratio": 2.0}}
    >>> solid_chain(case, 48, "01"), solid_chain(case, 96, "01"), solid_chain(case, 96, "02")
    ('', 'richardson/n96/', 'comparison/n96/')
    """
    grid_n = int(grid_n)
    if grid_n == int(case["pore"]["grid_n"]):
        return ""
    if snap in case["richardson"]["snapshots"] and grid_n == richardson_grid_n(case):
        return f"richardson/n{grid_n}/"
    return f"comparison/n{grid_n}/"


def conductivity_chain(case: dict[str, Any], conventions: str, grid_n: int,
                       snap: str) -> str:
    """Path prefix (under ``results/<case>/``) of the chain whose K of ``snap`` under
    ``conventions`` on ``grid_n`` cells the conventions comparison uses: the main or the
    Richardson chain when it has the same conventions and grid (:func:`solid_chain`), else
    the comparison's own ``"comparison/<conventions>/n<N>/"``.

    Parameters
    ----------
    case : dict
        A resolved case (as for :func:`solid_chain`, and its ``conventions`` label).
    conventions : str
        A name of :data:`CONVENTIONS`.
    grid_n : int
        Cells per side of the grid wanted.
    snap : str
        Snapshot id.

    Returns
    -------
    str
        ``""``, ``"richardson/n<N>/"`` or ``"comparison/<conventions>/n<N>/"``.

    Examples
    --------
    >>> case = {"pore": {"grid_n": 48}, "richardson": {"snapshots": ["01"], "ratio": 2.0},
    ...         "conventions": "as-printed"}
    >>> conductivity_chain(case, "as-printed", 96, "01")
    'richardson/n96/'
    >>> conductivity_chain(case, "hybge-flow3d", 96, "01")
    'comparison/hybge-flow3d/n96/'
    """
    if conventions == case["conventions"]:
        prefix = solid_chain(case, grid_n, snap)
        if not prefix.startswith("comparison/"):
            return prefix
    return f"comparison/{conventions}/n{int(grid_n)}/"


def check_richardson(case: dict[str, Any], cases: dict[str, dict],
                     ratio_floor: float) -> None:
    """The Richardson snapshots must be snapshots of the case; the fine grid must fit.

    ``ratio_floor`` is the schema's minimum of ``richardson.ratio``; a ``richardson.grid_n``
    given directly must keep that ratio to ``pore.grid_n`` too.
    """
    rich = case["richardson"]
    known = [s.snap for s in snapshots(case, cases)]
    for snap in rich["snapshots"]:
        if snap not in known:
            raise ConfigError(
                f"case {case['name']!r}, key 'richardson.snapshots': {snap!r} is not a snapshot "
                f"of this case; it has {known}"
            )
    if not rich["snapshots"]:
        return
    given = rich.get("grid_n") is not None
    key = "richardson.grid_n" if given else "richardson.ratio"
    fine, coarse = richardson_grid_n(case), int(case["pore"]["grid_n"])
    if fine > 1024:
        raise ConfigError(f"case {case['name']!r}, key {key!r}: fine grid {fine}^3 exceeds "
                          "1024 cells per side")
    # closer grids give no usable estimate
    if given and fine < ratio_floor * coarse:
        raise ConfigError(f"case {case['name']!r}, key {key!r}: fine grid {fine}^3 is less "
                          f"than {ratio_floor:g} times pore.grid_n ({coarse})")


def kept_snapshots(case: dict[str, Any], cases: dict[str, dict]) -> list[str]:
    """Snapshots of a case whose full Stokes fields are kept (``flow.keep_fields``)."""
    keep = case["flow"].get("keep_fields", [])
    if keep == "all":
        return [s.snap for s in snapshots(case, cases)]
    return list(keep)


def check_keep_fields(case: dict[str, Any], cases: dict[str, dict]) -> None:
    """``flow.keep_fields`` must name snapshots of the case."""
    keep = case["flow"].get("keep_fields", [])
    if keep == "all":
        return
    known = [s.snap for s in snapshots(case, cases)]
    for snap in keep:
        if snap not in known:
            raise ConfigError(
                f"case {case['name']!r}, key 'flow.keep_fields': {snap!r} is not a snapshot "
                f"of this case; it has {known}"
            )


def viewable(config: dict[str, Any], schema: dict[str, Any] | None = None) -> dict[str, bool]:
    """Which stages write ParaView sidecars: the top-level ``viewable`` key over the
    profile's ``viewable`` over the schema defaults (``{"dem": True, "pore": True,
    "flow": True}`` unless switched off; the paper profile of config/cases.yaml switches
    flow off).

    Stage scripts read this from the workflow config rather than from rule params, so that
    switching sidecars on or off reruns no job.
    """
    schema = schema or load_schema()
    props = schema["properties"]["viewable"]["properties"]
    out = {k: bool(v["default"]) for k, v in props.items()}
    profile = (config.get("profiles") or {}).get(config.get("profile"), {}) or {}
    for key, given in ((f"profiles.{config.get('profile')}.viewable", profile.get("viewable")),
                       ("viewable", config.get("viewable"))):
        given = given or {}
        unknown = sorted(set(given) - set(out))
        if unknown:
            raise ConfigError(f"key {key!r}: unknown stage(s) {unknown}; allowed: {sorted(out)}")
        out.update({k: bool(v) for k, v in given.items()})
    return out


def check_case(case: dict[str, Any], parent: dict[str, Any] | None = None) -> None:
    """Cross-field checks the schema cannot express; raise :class:`ConfigError`."""
    name = case["name"]
    dem, pore, upscale = case["dem"], case["pore"], case["upscale"]

    def fail(key: str, text: str) -> None:
        raise ConfigError(f"case {name!r}, key {key!r}: {text}")

    if dem["rmin"] >= dem["rmax"]:
        fail("dem.rmin", f"rmin ({dem['rmin']}) must be smaller than rmax ({dem['rmax']})")
    if "box_length" in dem and dem["rmax"] * dem["radius_scale"] * 6 > dem["box_length"]:
        fail("dem.box_length", "the box must span at least three largest diameters")
    loads = dem["loads_kpa"]
    peak = loads.index(max(loads))
    rising, falling = loads[: peak + 1], loads[peak:]
    if any(b <= a for a, b in zip(rising, rising[1:], strict=False)) or any(
        b >= a for a, b in zip(falling, falling[1:], strict=False)
    ):
        fail("dem.loads_kpa", f"loads must rise strictly, then fall strictly; got {loads}")
    if pore["trim"] * 2 + pore["pad"] >= 0.5 or 2 * upscale["inset"] + 2 * pore["trim"] >= 0.8:
        fail(
            "pore.trim",
            f"trim ({pore['trim']}), pad ({pore['pad']}) and inset ({upscale['inset']}) leave "
            "too little sample: need 2*trim + pad < 0.5 and 2*(trim + inset) < 0.8",
        )
    if round(pore["trim"] * pore["grid_n"]) < 0 or pore["grid_n"] < 16:
        fail("pore.grid_n", "need at least 16 voxels per side")
    if case["kind"] == "derived":
        rem = case["removal"]
        targets = rem["porosity_targets"]
        if any(b <= a for a, b in zip(targets, targets[1:], strict=False)):
            fail("removal.porosity_targets", f"targets must increase; got {targets}")
        parent_loads = parent["dem"]["loads_kpa"]
        rising_parent = parent_loads[: parent_loads.index(max(parent_loads)) + 1]
        for load in rem["loads_kpa"]:
            if load not in rising_parent:
                fail(
                    "removal.loads_kpa",
                    f"{load} kPa is not a loading-branch load of {case['parent']!r} "
                    f"(has {rising_parent})",
                )


def snapshots(case: dict[str, Any], cases: dict[str, dict] | None = None) -> list[SnapshotInfo]:
    """The geometries of a resolved case, in load order.

    For a derived case ``cases`` (all resolved cases) supplies the parent's loads.
    """
    if case["kind"] == "dem":
        return dem_levels(case["dem"]["loads_kpa"])
    assert cases is not None, "derived case needs the resolved cases"
    parent_levels = dem_levels(cases[case["parent"]]["dem"]["loads_kpa"])
    out = []
    for load in case["removal"]["loads_kpa"]:
        lvl = next(s for s in parent_levels if s.load_kpa == load and s.branch == "L")
        for k in range(1, len(case["removal"]["porosity_targets"]) + 1):
            out.append(SnapshotInfo(f"{lvl.level:02d}r{k}", lvl.level, lvl.load_kpa, "L", k))
    return out


def dem_levels(loads_kpa: list[float]) -> list[SnapshotInfo]:
    """DEM levels 1..K with their load and branch (L up to the peak, U after)."""
    peak = loads_kpa.index(max(loads_kpa))
    return [
        SnapshotInfo(f"{i + 1:02d}", i + 1, float(load), "L" if i <= peak else "U")
        for i, load in enumerate(loads_kpa)
    ]


def load_config(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        with open(p) as fh:
            data = yaml.safe_load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: config file not found") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: top level must be a mapping")
    return data


def load_configs(paths: list[str | Path]) -> dict[str, Any]:
    """Config files layered like ``snakemake --configfile A B``: each later file's keys
    merge into the earlier ones (:func:`merge_config`)."""
    if not paths:
        raise ConfigError("no config file given")
    out: dict[str, Any] = {}
    for path in paths:
        out = merge_config(out, load_config(path))
    return out


def merge_config(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` merged in (Snakemake's rule for config files: mappings
    recursively, anything else replaced); a new dict.

    >>> merge_config({"cases": {"A": {"dem": {"seed": 1}}}}, {"cases": {"A": {"pore": {}}}})
    {'cases': {'A': {'dem': {'seed': 1}, 'pore': {}}}}
    """
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_config(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def run_config_text(config: dict[str, Any], header: str = "") -> str:
    """The merged config of a run as YAML (``results/config.yaml``): every layer of
    ``--configfile`` and ``--config`` applied, so :func:`load_config` of the text gives the
    cases the run resolved. ``header`` lines become comments at the top.

    >>> text = run_config_text({"run_cases": ["A"], "cases": {"A": {"dem": {"seed": 1}}}},
    ...                        "made by flowup")
    >>> print(text)
    # made by flowup
    run_cases:
    - A
    cases:
      A:
        dem:
          seed: 1
    <BLANKLINE>
    """
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    return comment + yaml.safe_dump(_plain(config), sort_keys=False)


def _plain(value: Any) -> Any:
    """``value`` with Snakemake's config mappings and sequences as plain dicts and lists."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="flowup validate",
        description="Validate a cases.yaml, with any overlays layered on it, and print the "
        "resolved cases as JSON.",
    )
    parser.add_argument("config", nargs="*", default=["config/cases.yaml"],
                        help="a cases.yaml, then overlays merged into it in order as by "
                        "snakemake --configfile (default config/cases.yaml), e.g. "
                        "config/cases.yaml config/paper.yaml config/converged.yaml")
    parser.add_argument("--quiet", action="store_true", help="only report errors")
    args = parser.parse_args(argv)
    names = " + ".join(str(p) for p in args.config)
    try:
        cases = resolve_cases(load_configs(args.config))
    except ConfigError as exc:
        print(f"error: {names}: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(json.dumps(cases, indent=2, sort_keys=True))
    else:
        print(f"{names}: {len(cases)} cases OK ({', '.join(cases)})")
    return 0


def __getattr__(name: str) -> Any:
    # deprecated name (flowup 0.1): "Snapshot" is the DEM stage's class of spheres
    if name == "Snapshot":
        warnings.warn("flowup.config.Snapshot is deprecated and will be removed; use "
                      "flowup.config.SnapshotInfo (flowup.dem.snapshot.Snapshot holds the "
                      "spheres)", FutureWarning, stacklevel=2)
        return SnapshotInfo
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
