"""Parameters of the 1D nonlinear Biot model (paper §6, eq. (21)), SI units throughout."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class SourceTerm:
    """Fluid source ``f_f`` of (21b): ``rate`` on ``(x0, x1)`` for ``t_n <= t_off``.

    Attributes
    ----------
    x0, x1 : float
        Sub-interval of ``(0, length)`` carrying the source [m]; cells partly covered get
        the covered fraction.
    rate : float
        Volumetric source rate [1/s] (fluid volume per bulk volume per second).
    t_off : float
        Last time the source is on [s]: active at the backward-Euler time levels
        ``t_n <= t_off`` (``math.inf``: never switched off).
    """

    x0: float = 0.0
    x1: float = 0.0
    rate: float = 0.0
    t_off: float = math.inf

    def __post_init__(self) -> None:
        for name in ("x0", "x1", "rate"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"source.{name} must be finite, got {getattr(self, name)}")
        if self.x1 < self.x0:
            raise ValueError(f"source: x1 ({self.x1}) < x0 ({self.x0})")
        if math.isnan(self.t_off) or self.t_off < 0:
            raise ValueError(f"source.t_off must be >= 0, got {self.t_off}")


@dataclass(frozen=True)
class BiotParameters:
    """Data of the 1D Biot problem (21) on ``(0, length)`` and its discretization.

    Boundary conditions: ``u(0) = u(length) = 0`` (or a compressive traction ``traction_left``
    at ``x = 0``, used for Terzaghi verification), ``p(0) = 0``, no flux at ``x = length``.
    Initial state ``u = 0``, ``p = 0``, ``eta = eta0``.

    Attributes
    ----------
    length : float
        Domain length ``L`` [m].
    n_cells : int
        Number of cells ``M`` (``h = L / M``).
    tau : float
        Time step [s].
    t_end : float
        Final time [s] (``round(t_end / tau)`` backward-Euler steps).
    lame_lambda, lame_mu : float
        Lame coefficients ``lambda``, ``mu`` [Pa]; in 1D only ``lambda + 2 mu`` enters.
    biot_alpha : float
        Biot coefficient ``alpha`` [1].
    c0 : float
        Specific storage ``c0`` [1/Pa].
    viscosity : float
        Fluid viscosity ``mu_f`` [Pa s] (Darcy flux ``q = -kappa/mu_f p_x``).
    eta0 : float
        Initial porosity [1] (uniform).
    source : SourceTerm
        Fluid source of (21b).
    traction_left : float or None
        Compressive load [Pa] applied at ``x = 0`` instead of ``u(0) = 0`` (None: fixed).
    p_eq_tol : float
        Pressure [Pa] below which the medium counts as at equilibrium (``T_eq``).
    """

    length: float = 1.0
    n_cells: int = 50
    tau: float = 0.01
    t_end: float = 10.0
    lame_lambda: float = 2.8846e7
    lame_mu: float = 1.9231e7
    biot_alpha: float = 1.0
    c0: float = 1e-6
    viscosity: float = 1e-3
    eta0: float = 0.35
    source: SourceTerm = field(default_factory=SourceTerm)
    traction_left: float | None = None
    p_eq_tol: float = 1.0

    def __post_init__(self) -> None:
        def positive(name: str) -> None:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")

        for name in ("length", "tau", "t_end", "viscosity", "p_eq_tol", "lame_mu"):
            positive(name)
        if not (isinstance(self.n_cells, int) and self.n_cells >= 2):
            raise ValueError(f"n_cells must be an integer >= 2, got {self.n_cells!r}")
        if not (math.isfinite(self.lame_lambda) and self.lame_lambda + 2 * self.lame_mu > 0):
            raise ValueError("lame_lambda + 2 lame_mu must be positive")
        if not (math.isfinite(self.biot_alpha) and self.biot_alpha >= 0):
            raise ValueError(f"biot_alpha must be >= 0, got {self.biot_alpha}")
        if not (math.isfinite(self.c0) and self.c0 >= 0):
            raise ValueError(f"c0 must be >= 0, got {self.c0}")
        if not (0 < self.eta0 < 1):
            raise ValueError(f"eta0 must be a porosity in (0, 1), got {self.eta0}")
        if not isinstance(self.source, SourceTerm):
            raise TypeError("source must be a SourceTerm")
        if self.source.x0 < 0 or self.source.x1 > self.length:
            raise ValueError(
                f"source interval ({self.source.x0}, {self.source.x1}) outside (0, {self.length})"
            )
        if self.traction_left is not None and not math.isfinite(self.traction_left):
            raise ValueError("traction_left must be finite or None")
        if self.c0 == 0 and self.biot_alpha == 0:
            raise ValueError("c0 = 0 and biot_alpha = 0 leave the pressure undetermined")

    @property
    def h(self) -> float:
        """Cell size ``L / M`` [m]."""
        return self.length / self.n_cells

    @property
    def n_steps(self) -> int:
        """Number of backward-Euler steps, ``round(t_end / tau)`` (at least 1)."""
        return max(1, int(round(self.t_end / self.tau)))

    @property
    def constrained_modulus(self) -> float:
        """``lambda + 2 mu`` [Pa], the 1D (oedometric) stiffness."""
        return self.lame_lambda + 2.0 * self.lame_mu

    def to_dict(self) -> dict[str, Any]:
        """Plain dictionary (JSON-serialisable; ``inf`` t_off as the string "inf")."""
        d = asdict(self)
        if math.isinf(d["source"]["t_off"]):
            d["source"]["t_off"] = "inf"
        return d


@dataclass(frozen=True)
class PicardOptions:
    """Fixed-point iteration on the porosity within each time step.

    Attributes
    ----------
    enabled : bool
        False: time-lagged permeability (paper (25a)), one solve per step.
    tol : float
        Stop when ``max |eta^{n,k+1} - eta^{n,k}|`` is below this [1].
    max_iter : int
        Maximum solves per step; not converging raises ``RuntimeError``.
    """

    enabled: bool = False
    tol: float = 1e-12
    max_iter: int = 50

    def __post_init__(self) -> None:
        if not (self.tol > 0):
            raise ValueError(f"picard.tol must be positive, got {self.tol}")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ValueError(f"picard.max_iter must be an integer >= 1, got {self.max_iter}")
