"""LIGGGHTS input decks: material and time-step numbers, wall plates, data file, templates.

Pure functions build a :class:`DeckParams` from a resolved ``dem`` config section and the
current box; :func:`render_deck` fills a Jinja2 template of ``liggghts_templates/``. Only
numbers reach a deck: every value passes :func:`num` (finite int/float, formatted with 10
significant digits); file names inside a run directory are fixed constants.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowup.data import templates_dir

#: the deck templates shipped as package data (``liggghts_templates/`` links to them)
TEMPLATE_DIR = templates_dir()
WALLS = ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi")
#: plate margin beyond the box, as a fraction of the box edge (edges of the plates overlap)
PLATE_MARGIN = 0.12
#: simulation domain margin beyond the box (must contain the plates), fraction of the edge
DOMAIN_MARGIN = 0.15


#: the only strings that reach a deck (header comment): validated case name / version
_SAFE_TEXT = re.compile(r"^[A-Za-z0-9_.+-]{0,40}$")


class DeckError(ValueError):
    """A value cannot be put into a deck (not a finite number, or an unstable setting)."""


def num(value: Any, name: str = "value") -> str:
    """Format a validated number for a deck.

    Parameters
    ----------
    value : int or float
        The number (bool, str and non-finite values are rejected).
    name : str
        Name used in the error message.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise DeckError(f"{name}: {value!r} is not a number")
    if not math.isfinite(float(value)):
        raise DeckError(f"{name}: {value!r} is not finite")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return format(float(value), ".10g")


def rayleigh_time(rmin: float, density: float, shear_modulus: float, poisson_ratio: float) -> float:
    """Rayleigh time of the smallest sphere, s.

    ``T_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766)``.
    """
    return float(
        math.pi * rmin * math.sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766)
    )


def youngs_modulus(shear_modulus: float, poisson_ratio: float) -> float:
    """``E = 2 G (1 + nu)``, Pa."""
    return 2.0 * shear_modulus * (1.0 + poisson_ratio)


def plate_stl(name: str, axis: int, coord: float, lo: np.ndarray, hi: np.ndarray) -> str:
    """ASCII STL of a square 2-triangle plate normal to ``axis`` at ``coord`` (m).

    The plate spans the box face plus :data:`PLATE_MARGIN` of the edge on every side, so
    that the six plates overlap at the edges and no sphere can slip between two walls.
    """
    u, v = [i for i in range(3) if i != axis]
    m = PLATE_MARGIN * float(np.max(hi - lo))
    a_u, b_u = lo[u] - m, hi[u] + m
    a_v, b_v = lo[v] - m, hi[v] + m

    def pt(pu: float, pv: float) -> list[float]:
        p = [0.0, 0.0, 0.0]
        p[axis], p[u], p[v] = coord, pu, pv
        return p

    tris = [
        (pt(a_u, a_v), pt(b_u, a_v), pt(b_u, b_v)),
        (pt(a_u, a_v), pt(b_u, b_v), pt(a_u, b_v)),
    ]
    normal = ["0", "0", "0"]
    normal[axis] = "1"
    lines = [f"solid {name}"]
    for tri in tris:
        lines.append(f"  facet normal {' '.join(normal)}")
        lines.append("    outer loop")
        lines += [f"      vertex {num(p[0])} {num(p[1])} {num(p[2])}" for p in tri]
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def wall_plates(box_lo: np.ndarray, box_hi: np.ndarray) -> dict[str, str]:
    """STL text of the six plates (``{"xlo.stl": text, ...}``) at the current box faces."""
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    out = {}
    for k, name in enumerate(WALLS):
        axis = k // 2
        coord = lo[axis] if name.endswith("lo") else hi[axis]
        out[f"{name}.stl"] = plate_stl(name, axis, coord, lo, hi)
    return out


def data_file(positions: np.ndarray, radii: np.ndarray, density: float,
              box_lo: np.ndarray, box_hi: np.ndarray) -> str:
    """LIGGGHTS ``read_data`` text (atom_style granular: id type diameter density x y z).

    The simulation domain is the box enlarged by :data:`DOMAIN_MARGIN` of its edge on each
    side (the walls are meshes inside it).
    """
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    m = DOMAIN_MARGIN * float(np.max(hi - lo))
    head = ["flowup packing (atom_style granular)", "", f"{len(radii)} atoms", "2 atom types", ""]
    for k, ax in enumerate("xyz"):
        head.append(f"{num(lo[k] - m)} {num(hi[k] + m)} {ax}lo {ax}hi")
    head += ["", "Atoms", ""]
    rho = num(float(density), "density")
    body = [
        f"{i + 1} 1 {2.0 * r:.10e} {rho} {x[0]:.10e} {x[1]:.10e} {x[2]:.10e}"
        for i, (x, r) in enumerate(zip(np.asarray(positions), np.asarray(radii), strict=True))
    ]
    return "\n".join(head + body) + "\n"


@dataclass(frozen=True)
class DeckParams:
    """Numbers of one deck (all already formatted strings, except ``walls``).

    Built by :func:`deck_params`; attributes are documented there.
    """

    case: str
    version: str
    level: str
    skin: str
    youngs_modulus: str
    poisson_ratio: str
    restitution: str
    friction: str
    wall_friction: str
    timestep: str
    timestep_fraction: str
    rayleigh_time: str
    check_every: str
    target_stress: str
    vel_max: str
    servo_gain: str
    mean_area: str
    thermo_every: str
    chunk: str
    max_attempts: str
    max_servo_chunks: str
    min_hold: str
    max_hold_chunks: str
    ufr_tol: str
    stress_tol: str
    servo_tol: str
    quench_every: str
    quench_ufr: str
    max_quench: str
    free_steps: str
    walls: list[dict[str, str]] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def timestep_of(dem: Mapping[str, Any]) -> tuple[float, float]:
    """(time step, Rayleigh time) in s for a resolved ``dem`` section."""
    rmin = dem["rmin"] * dem["radius_scale"]
    t_r = rayleigh_time(rmin, dem["density"], dem["shear_modulus"], dem["poisson_ratio"])
    return dem["timestep_fraction"] * t_r, t_r


def deck_params(
    dem: Mapping[str, Any],
    stage: str,
    target_stress: float,
    box_lo: np.ndarray,
    box_hi: np.ndarray,
    mean_area: float,
    case: str = "",
    version: str = "",
    level: int = 0,
) -> DeckParams:
    """Numbers of a preparation (``stage="prepare"``) or load-level (``"level"``) deck.

    Parameters
    ----------
    dem : mapping
        Resolved ``dem`` config section (see the schema for keys and units).
    stage : {"prepare", "level"}
        Preparation (relax + hydrostatic servo; ``preparation_friction`` between spheres) or
        one oedometric load level (``friction``).
    target_stress : float
        Servo target stress, Pa (> 0).
    box_lo, box_hi : array (3,)
        Current inner faces of the walls, m.
    mean_area : float
        Mean ``pi r^2`` of the spheres, m^2 (normalises the unbalanced-force ratio).
    case, version : str
        For the deck header only (validated names).
    level : int
        Load level index (0 = preparation).
    """
    if stage not in ("prepare", "level"):
        raise DeckError(f"stage must be 'prepare' or 'level', got {stage!r}")
    if not target_stress > 0:
        raise DeckError(
            f"target stress must be > 0 (a servo target of zero is invalid), got {target_stress}"
        )
    for label, text in (("case", case), ("version", version)):
        if not _SAFE_TEXT.match(str(text)):
            raise DeckError(f"{label} {text!r} may only hold letters, digits and _ . + -")
    dt, t_r = timestep_of(dem)
    rmin = dem["rmin"] * dem["radius_scale"]
    skin = dem["skin_fraction"] * rmin
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    edge = float(np.max(hi - lo))
    vel_max = dem["servo_strain_rate"] * edge
    if vel_max >= skin / (2.0 * dt):
        raise DeckError(
            f"servo wall speed {vel_max:.3g} m/s (servo_strain_rate x box) must be below "
            f"skin/(2 dt) = {skin / (2 * dt):.3g} m/s"
        )
    mult = dem["equilibration_multiplier"]
    chunk = int(dem["check_steps"])
    hold = int(round(dem["equilibration_steps"] * mult))
    walls = []
    for k, name in enumerate(WALLS):
        axis = k // 2
        com = 0.5 * (lo + hi)
        com[axis] = lo[axis] if name.endswith("lo") else hi[axis]
        ax = ["0", "0", "0"]
        ax[axis] = "1"
        walls.append({"name": name, "file": f"{name}.stl",
                      "com": " ".join(num(c) for c in com), "axis": " ".join(ax)})
    friction = dem["preparation_friction"] if stage == "prepare" else dem["friction"]
    return DeckParams(
        case=str(case),
        version=str(version),
        level=f"{int(level):02d}",
        skin=num(skin, "skin"),
        youngs_modulus=num(youngs_modulus(dem["shear_modulus"], dem["poisson_ratio"]), "E"),
        poisson_ratio=num(float(dem["poisson_ratio"]), "poisson_ratio"),
        restitution=num(float(dem["restitution"]), "restitution"),
        friction=num(float(friction), "friction"),
        wall_friction=num(float(dem["wall_friction"]), "wall_friction"),
        timestep=num(dt, "timestep"),
        timestep_fraction=num(float(dem["timestep_fraction"]), "timestep_fraction"),
        rayleigh_time=num(t_r, "rayleigh_time"),
        check_every=num(10 * chunk, "check_every"),
        target_stress=num(float(target_stress), "target_stress"),
        vel_max=num(vel_max, "vel_max"),
        servo_gain=num(float(dem["servo_gain" if stage == "level" else "hydrostatic_servo_gain"]),
                       "servo_gain"),
        mean_area=num(float(mean_area), "mean_area"),
        thermo_every=num(chunk, "thermo"),
        chunk=num(chunk, "check_steps"),
        max_attempts=num(int(dem["max_attempts"]), "max_attempts"),
        max_servo_chunks=num(int(math.ceil(dem["max_servo_steps"] * mult / chunk)), "servo"),
        min_hold=num(hold, "equilibration_steps"),
        max_hold_chunks=num(int(math.ceil(dem["max_hold_steps"] * mult / chunk)), "hold"),
        ufr_tol=num(float(dem["ufr_tolerance"]) / mult, "ufr_tolerance"),
        stress_tol=num(float(dem["stress_tolerance"]), "stress_tolerance"),
        # the servo phase aims at a third of the tolerance, so that the relaxation of the
        # stress while the wall is held rarely pushes it out again
        servo_tol=num(float(dem["stress_tolerance"]) / 3.0, "servo_tolerance"),
        quench_every=num(int(dem["quench_every"]), "quench_every"),
        quench_ufr=num(float(dem["quench_ufr"]), "quench_ufr"),
        max_quench=num(int(dem["max_quench"]), "max_quench"),
        free_steps=num(int(round(dem["free_steps"] * mult)), "free_steps"),
        walls=walls,
    )


def render_deck(template: str, params: DeckParams, template_dir: str | Path | None = None) -> str:
    """Render ``liggghts_templates/<template>`` with the deck numbers (strict: an undefined
    name is an error, so no placeholder can stay unrendered)."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir or TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    return env.get_template(template).render(d=params.as_dict())
