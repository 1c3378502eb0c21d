"""YAML study files of the Biot stage (``flowup biot STUDY.yaml``); format in docs/biot.md.

Example (paper Example 6.1 with ``alpha_CK = 7``)::

    name: ex61_ck7
    length: 1.0            # m
    M: 50                  # cells
    tau: 0.01              # s
    t_end: 10.0            # s
    lambda: 2.8846e+7      # Pa
    mu: 1.9231e+7          # Pa
    alpha: 1.0             # Biot coefficient
    c0: 1.0e-6             # 1/Pa
    mu_f: 1.0e-3           # Pa s
    kappa0: 1.0e-9         # m^2
    eta0: 0.35             # initial porosity
    source: {x0: 0.2, x1: 0.4, rate: 10.0, t_off: 3.0}
    permeability: {model: carman_kozeny, exponent: 7, eta_ref: 0.35}
    picard: {enabled: false, tol: 1.0e-12, max_iter: 50}
    output: {every: 10, times: [0.2, 3.0, 5.0]}

Numbers written like ``1e-6`` (no dot) are strings for YAML 1.1 parsers; they are accepted
and converted.  Every error names the offending key.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from flowup.biot.params import BiotParameters, PicardOptions, SourceTerm
from flowup.biot.permeability import (
    CarmanKozenyPermeability,
    ConstantPermeability,
    PermeabilityModel,
    TablePermeability,
)
from flowup.data import biot_examples_dir

if TYPE_CHECKING:
    from flowup.biot.solver import BiotResult, Method
    from flowup.fit.carman_kozeny import CKFit


class StudyError(ValueError):
    """Invalid study file; the message names the file and the key."""


_TOP = {
    "name": "str",
    "description": "str",
    "length": "pos",
    "M": "int",
    "tau": "pos",
    "t_end": "pos",
    "lambda": "num",
    "mu": "pos",
    "alpha": "nonneg",
    "c0": "nonneg",
    "mu_f": "pos",
    "kappa0": "pos",
    "eta0": "porosity",
    "traction_left": "num?",
    "p_eq": "pos",
    "source": "map",
    "permeability": "map",
    "picard": "map",
    "output": "map",
}
_REQUIRED = ("length", "M", "tau", "t_end", "lambda", "mu", "c0", "mu_f", "kappa0", "eta0")
_SOURCE = {"x0": "num", "x1": "num", "rate": "num", "t_off": "t_off"}
_PERM = {
    "model": "str",
    "exponent": "num",
    "eta_ref": "porosity",
    "table": "str",
    "branch": "str?",
    "component": "str",
    "extrapolation": "str",
    "monotone": "str",
    "tail_exponent": "num?",
    "viscosity": "pos",
    "units": "str",
    "relative": "bool",
}
_PICARD = {"enabled": "bool", "tol": "pos", "max_iter": "int"}
_OUTPUT = {"every": "int?", "times": "times"}
MODELS = ("constant", "carman_kozeny", "table")


def _num(value: Any) -> float:
    if isinstance(value, bool):
        raise TypeError
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        return float(value.strip())
    raise TypeError


def _check(where: str, key: str, kind: str, value: Any) -> Any:
    full = key if not where else f"{where}.{key}"
    optional = kind.endswith("?")
    kind = kind.rstrip("?")
    if value is None:
        if optional:
            return None
        raise StudyError(f"key {full!r}: must not be empty")
    try:
        if kind == "str":
            if not isinstance(value, str):
                raise TypeError
            return value
        if kind == "bool":
            if not isinstance(value, bool):
                raise TypeError
            return value
        if kind == "map":
            if not isinstance(value, Mapping):
                raise TypeError
            return dict(value)
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                if isinstance(value, float) and value.is_integer():
                    return int(value)
                raise TypeError
            if value < 1:
                raise StudyError(f"key {full!r}: must be >= 1, got {value}")
            return int(value)
        if kind == "times":
            if not isinstance(value, (list, tuple)):
                raise TypeError
            return tuple(_num(v) for v in value)
        if kind == "t_off":
            if isinstance(value, str) and value.strip().lower() in ("inf", "never", "none"):
                return math.inf
            v = _num(value)
        else:
            v = _num(value)
    except (TypeError, ValueError):
        raise StudyError(
            f"key {full!r}: expected {kind}, got {value!r} ({type(value).__name__})"
        ) from None
    if math.isnan(v) or (math.isinf(v) and kind != "t_off"):
        raise StudyError(f"key {full!r}: must be finite, got {value!r}")
    if kind == "pos" and not v > 0:
        raise StudyError(f"key {full!r}: must be positive, got {value!r}")
    if kind in ("nonneg", "t_off") and not v >= 0:
        raise StudyError(f"key {full!r}: must be >= 0, got {value!r}")
    if kind == "porosity" and not 0 < v < 1:
        raise StudyError(f"key {full!r}: must be a porosity in (0, 1), got {value!r}")
    return v


def _section(where: str, raw: Mapping[str, Any], spec: Mapping[str, str]) -> dict[str, Any]:
    unknown = [k for k in raw if k not in spec]
    if unknown:
        prefix = f"{where}." if where else ""
        raise StudyError(
            f"unknown key(s) {[prefix + str(k) for k in unknown]} "
            f"(allowed{' in ' + where if where else ''}: {sorted(spec)})"
        )
    return {k: _check(where, k, spec[k], v) for k, v in raw.items()}


@dataclass(frozen=True)
class Study:
    """A validated Biot study.

    Attributes
    ----------
    name : str
    params : BiotParameters
    permeability : PermeabilityModel
    picard : PicardOptions
    store_times : tuple of float
        Times [s] whose profiles are stored.
    store_every : int or None
        Store every k-th step too.
    config : dict
        The validated study as plain data (for provenance/hashing).
    path : Path or None
        Study file, if read from one.
    """

    name: str
    params: BiotParameters
    permeability: PermeabilityModel
    picard: PicardOptions
    store_times: tuple[float, ...] = ()
    store_every: int | None = None
    config: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def run(self, method: Method = "banded") -> BiotResult:
        """Simulate this study (see :func:`flowup.biot.simulate`)."""
        from flowup.biot.solver import simulate

        return simulate(self.params, self.permeability, self.store_times, self.store_every,
                        self.picard, method)


def _permeability(cfg: Mapping[str, Any], kappa0: float, eta0: float, mu_f: float,
                  base: Path | None) -> PermeabilityModel:
    model = cfg.get("model", "constant")
    if model not in MODELS:
        raise StudyError(f"key 'permeability.model': must be one of {MODELS}, got {model!r}")
    allowed = {
        "constant": {"model"},
        "carman_kozeny": {"model", "exponent", "eta_ref"},
        "table": {"model", "table", "branch", "component", "extrapolation", "monotone",
                  "tail_exponent", "viscosity", "units", "relative", "eta_ref"},
    }[model]
    extra = sorted(set(cfg) - allowed)
    if extra:
        raise StudyError(
            f"key(s) {['permeability.' + k for k in extra]} not used by model {model!r} "
            f"(allowed: {sorted(allowed)})"
        )
    if model == "constant":
        return ConstantPermeability(kappa0)
    if model == "carman_kozeny":
        if "exponent" not in cfg:
            raise StudyError("key 'permeability.exponent': required for model carman_kozeny")
        return CarmanKozenyPermeability(kappa0, cfg["exponent"], cfg.get("eta_ref", eta0))
    # table
    from flowup.fit.io import TableError
    from flowup.fit.lookup import EXTRAPOLATIONS, PermeabilityTable

    if "table" not in cfg:
        raise StudyError("key 'permeability.table': required for model table (a CSV path)")
    path = Path(cfg["table"])
    if not path.is_absolute() and base is not None:
        path = base / path
    extrapolation = cfg.get("extrapolation", "clamp")
    if extrapolation not in EXTRAPOLATIONS:
        raise StudyError(
            f"key 'permeability.extrapolation': must be one of {EXTRAPOLATIONS}, "
            f"got {extrapolation!r}"
        )
    units = cfg.get("units", "si")
    if units not in ("si", "paper"):
        raise StudyError(f"key 'permeability.units': must be 'si' or 'paper', got {units!r}")
    try:
        table = PermeabilityTable.from_csv(
            path,
            branch=cfg.get("branch"),
            component=cfg.get("component", "mean"),
            extrapolation=extrapolation,
            monotone=cfg.get("monotone", "isotonic"),
            tail_exponent=cfg.get("tail_exponent"),
            units="m^2/(Pa s)" if units == "si" else "cm^2/(Pa s)",
        )
    except (TableError, KeyError, ValueError) as exc:
        raise StudyError(f"key 'permeability.table': {exc}") from exc
    relative = cfg.get("relative", False)
    return TablePermeability(
        table=table,
        viscosity=cfg.get("viscosity", mu_f),
        units=units,
        relative=relative,
        kappa0=kappa0 if relative else None,
        eta_ref=cfg.get("eta_ref", eta0) if relative else None,
        source=str(path),
    )


def _plain(obj: Any) -> Any:
    """JSON-friendly copy (tuples -> lists, inf -> "inf")."""
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return "inf" if obj > 0 else "-inf"
    return obj


def load_study(study: str | os.PathLike | Mapping[str, Any]) -> Study:
    """Read and validate a study (YAML file path, or an already-parsed mapping).

    Parameters
    ----------
    study : path-like or mapping
        YAML file, or its content as a mapping (relative table paths are then resolved
        against the current directory).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        Naming the file and the offending key.

    Examples
    --------
    The paper's Example 6.1 with alpha_CK = 7 (shipped with the package) reproduces its
    Table 3 row: ||u||_inf = 0.9784 mm and ||p||_inf = 625.0 kPa at t = 3 s, T_eq = 8.59 s:

    >>> from flowup.biot.solver import metrics
    >>> from flowup.data import biot_examples_dir
    >>> study = load_study(biot_examples_dir() / "ex61_ck7.yaml")
    >>> study.name, study.params.n_cells
    ('ex61_ck7', 50)
    >>> m = metrics(study.run())
    >>> round(m["u_inf_mm"], 4), round(m["p_inf_kpa"], 1), m["T_eq"]
    (0.9784, 625.0, 8.59)
    """
    path: Path | None = None
    if isinstance(study, Mapping):
        raw: Any = dict(study)
        label = "<study>"
    else:
        path = Path(study)
        label = str(path)
        try:
            raw = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise StudyError(f"{label}: cannot read study file: {exc}") from exc
        except yaml.YAMLError as exc:
            raise StudyError(f"{label}: not valid YAML: {exc}") from exc
    try:
        return _build(raw, path)
    except StudyError as exc:
        raise StudyError(f"{label}: {exc}") from None
    except (TypeError, ValueError) as exc:  # from the dataclass validators
        raise StudyError(f"{label}: {exc}") from None


def _build(raw: Any, path: Path | None) -> Study:
    if not isinstance(raw, Mapping):
        raise StudyError("a study must be a YAML mapping of keys to values")
    top = _section("", raw, _TOP)
    missing = [k for k in _REQUIRED if k not in top]
    if missing:
        raise StudyError(f"missing required key(s) {missing}")
    src = _section("source", top.get("source", {}), _SOURCE)
    if src and not {"x0", "x1", "rate"} <= set(src):
        lacking = sorted({"x0", "x1", "rate"} - set(src))
        raise StudyError(f"key(s) {['source.' + k for k in lacking]} required with a source")
    perm_raw = _section("permeability", top.get("permeability", {"model": "constant"}), _PERM)
    pic = _section("picard", top.get("picard", {}), _PICARD)
    out = _section("output", top.get("output", {}), _OUTPUT)
    try:
        source = SourceTerm(
            x0=src.get("x0", 0.0), x1=src.get("x1", 0.0), rate=src.get("rate", 0.0),
            t_off=src.get("t_off", math.inf),
        )
    except ValueError as exc:
        raise StudyError(f"key 'source': {exc}") from None
    try:
        params = BiotParameters(
            length=top["length"],
            n_cells=top["M"],
            tau=top["tau"],
            t_end=top["t_end"],
            lame_lambda=top["lambda"],
            lame_mu=top["mu"],
            biot_alpha=top.get("alpha", 1.0),
            c0=top["c0"],
            viscosity=top["mu_f"],
            eta0=top["eta0"],
            source=source,
            traction_left=top.get("traction_left"),
            p_eq_tol=top.get("p_eq", 1.0),
        )
    except ValueError as exc:
        raise StudyError(f"parameters: {exc}") from None
    n = params.n_steps
    if abs(n * params.tau - params.t_end) > 1e-9 * params.t_end:
        raise StudyError(f"key 't_end': {params.t_end} is not a multiple of tau={params.tau}")
    for t in out.get("times", ()):
        if not 0 <= t <= params.t_end * (1 + 1e-12):
            raise StudyError(f"key 'output.times': {t} outside [0, t_end={params.t_end}]")
    try:
        picard = PicardOptions(
            enabled=pic.get("enabled", False), tol=pic.get("tol", 1e-12),
            max_iter=pic.get("max_iter", 50),
        )
    except ValueError as exc:
        raise StudyError(f"key 'picard': {exc}") from None
    base = path.parent if path is not None else None
    try:
        permeability = _permeability(perm_raw, top["kappa0"], top["eta0"], top["mu_f"], base)
    except ValueError as exc:
        if isinstance(exc, StudyError):
            raise
        raise StudyError(f"key 'permeability': {exc}") from None
    name = top.get("name") or (path.stem if path is not None else "study")
    config = _plain({**top, "source": src, "permeability": perm_raw, "picard": pic,
                     "output": out})
    return Study(
        name=name,
        params=params,
        permeability=permeability,
        picard=picard,
        store_times=tuple(out.get("times", ())),
        store_every=out.get("every"),
        config=config,
        path=path,
    )


def example_names() -> list[str]:
    """Names of the shipped Biot example studies (file stems in
    :func:`flowup.data.biot_examples_dir`, sorted).

    Examples
    --------
    >>> "ex61_ck7" in example_names()
    True
    """
    return sorted(p.stem for p in biot_examples_dir().glob("*.yaml"))


def case_study(base: Mapping[str, Any], fit: CKFit, name: str) -> dict[str, Any]:
    """Study of a pipeline case: ``base`` (e.g. Example 6.1) with the case's fitted kappa(eta).

    The Biot examples run near eta0 = 0.35 while the DEM packings sit near 0.37-0.39, so the
    case enters through the *shape* of its Carman-Kozeny law: kappa = kappa0 (eta/eta0)^alpha2
    with alpha2 the normalized exponent of the case's fit (``ck_fit.json``), anchored at the
    study's own kappa0 and eta0 (the paper's intent in §6.3).

    Parameters
    ----------
    base : mapping
        Study content (as read from YAML); not modified.
    fit : CKFit
        The case's mean-diagonal fit (:func:`flowup.fit.io.read_fit` ``.mean``); its
        ``alpha2`` is used (``alpha1`` when there is no normalized fit).
    name : str
        Name of the new study.
    """
    exponent = fit.alpha2
    if not math.isfinite(exponent):
        exponent = fit.alpha1
    if not math.isfinite(exponent):
        raise StudyError(f"study {name!r}: the case's fit has no finite alpha2/alpha1")
    out = {k: v for k, v in base.items() if k != "permeability"}
    out["name"] = name
    out["description"] = (
        f"{base.get('description', '')} -- kappa(eta) from the case fit, alpha = {exponent:.4g}"
    ).strip(" -")
    out["permeability"] = {
        "model": "carman_kozeny",
        "exponent": float(exponent),
        "eta_ref": base.get("eta0", 0.35),
    }
    return out
