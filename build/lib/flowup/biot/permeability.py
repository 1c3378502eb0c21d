"""Permeability models ``kappa(eta)`` [m^2] for the Biot stage (paper (4), (22), (25c)).

Every model is a frozen dataclass callable on a porosity array (returns a new array, in
m^2) with a ``describe()`` dictionary for provenance.

* :class:`ConstantPermeability`: ``kappa = kappa0`` (linear Biot);
* :class:`CarmanKozenyPermeability`: ``kappa = kappa0 (eta / eta_ref)^exponent``;
* :class:`TablePermeability`: a fit-stage look-up table ``K(eta)``.

Table conversion (be explicit): fit-stage tables hold the *conductivity* ``K`` in
m^2/(Pa s) computed with the Stokes viscosity ``mu_s``; the intrinsic permeability is
``kappa = K * mu_s`` [m^2] (``viscosity`` below, by default the Biot study's ``mu_f``, i.e.
the Stokes solve used the same fluid). Tables in the paper's units (cm^2/(Pa s) for a
1 cm box and 1 Pa s, ``units="paper"``) are converted with
:func:`flowup.fit.from_paper_units` first (``kappa = K_SI * 1 Pa s``). With ``relative``
the table only supplies the shape: ``kappa = kappa0 K(eta) / K(eta_ref)`` (unit-free).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from flowup.fit.lookup import PermeabilityTable
from flowup.fit.units import PAPER_BOX_LENGTH, PAPER_VISCOSITY, from_paper_units


class PermeabilityModel(Protocol):
    """``kappa(eta)``: porosity [1] -> permeability [m^2], elementwise, pure."""

    def __call__(self, porosity: ArrayLike) -> np.ndarray: ...

    def describe(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class ConstantPermeability:
    """``kappa = kappa0`` [m^2], independent of porosity."""

    kappa0: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kappa0) and self.kappa0 > 0):
            raise ValueError(f"kappa0 must be a positive permeability in m^2, got {self.kappa0}")

    def __call__(self, porosity: ArrayLike) -> np.ndarray:
        return np.full(np.shape(porosity), float(self.kappa0))

    def describe(self) -> dict[str, Any]:
        return {"model": "constant", "kappa0": self.kappa0}


@dataclass(frozen=True)
class CarmanKozenyPermeability:
    """``kappa = kappa0 (eta / eta_ref)^exponent`` [m^2] (paper (4), normalized form).

    Attributes
    ----------
    kappa0 : float
        Permeability at ``eta = eta_ref`` [m^2].
    exponent : float
        ``alpha_CK`` [1] (0 gives the constant model).
    eta_ref : float
        Reference porosity [1].
    """

    kappa0: float
    exponent: float
    eta_ref: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.kappa0) and self.kappa0 > 0):
            raise ValueError(f"kappa0 must be a positive permeability in m^2, got {self.kappa0}")
        if not np.isfinite(self.exponent):
            raise ValueError(f"exponent must be finite, got {self.exponent}")
        if not (0 < self.eta_ref <= 1):
            raise ValueError(f"eta_ref must be a porosity in (0, 1], got {self.eta_ref}")

    def __call__(self, porosity: ArrayLike) -> np.ndarray:
        eta = np.asarray(porosity, dtype=float)
        if np.any(~(eta > 0)):
            raise ValueError("porosity must stay positive for the Carman-Kozeny law")
        return self.kappa0 * (eta / self.eta_ref) ** self.exponent

    def describe(self) -> dict[str, Any]:
        return {
            "model": "carman_kozeny",
            "kappa0": self.kappa0,
            "exponent": self.exponent,
            "eta_ref": self.eta_ref,
        }


@dataclass(frozen=True)
class TablePermeability:
    """Permeability from a conductivity look-up table (see module docstring).

    Attributes
    ----------
    table : PermeabilityTable
        ``K(eta)`` look-up (PCHIP in ``(eta, ln K)``, extrapolation policy of the table).
    viscosity : float
        Viscosity [Pa s] the table's conductivities were computed with (``kappa = K mu``).
    units : {"si", "paper"}
        Units of the table's ``K``: m^2/(Pa s), or the paper's cm^2/(Pa s) at L = 1 cm and
        1 Pa s (then ``viscosity`` is ignored).
    relative : bool
        If True, ``kappa = kappa0 K(eta) / K(eta_ref)``.
    kappa0 : float or None
        [m^2], required when ``relative``.
    eta_ref : float or None
        [1], required when ``relative``.
    source : str
        Where the table came from (for provenance).
    """

    table: PermeabilityTable
    viscosity: float = 1e-3
    units: str = "si"
    relative: bool = False
    kappa0: float | None = None
    eta_ref: float | None = None
    source: str = ""

    def __post_init__(self) -> None:
        if self.units not in ("si", "paper"):
            raise ValueError(f"units must be 'si' or 'paper', got {self.units!r}")
        if not (np.isfinite(self.viscosity) and self.viscosity > 0):
            raise ValueError(f"viscosity must be positive (Pa s), got {self.viscosity}")
        if self.relative:
            if self.kappa0 is None or not (self.kappa0 > 0):
                raise ValueError("relative table permeability needs kappa0 > 0")
            if self.eta_ref is None or not (0 < self.eta_ref <= 1):
                raise ValueError("relative table permeability needs eta_ref in (0, 1]")

    def _kappa_absolute(self, porosity: ArrayLike) -> np.ndarray:
        K = self.table(porosity)
        if self.units == "paper":
            return from_paper_units(K, PAPER_BOX_LENGTH, PAPER_VISCOSITY) * PAPER_VISCOSITY
        return K * self.viscosity

    def __call__(self, porosity: ArrayLike) -> np.ndarray:
        if not self.relative:
            return self._kappa_absolute(porosity)
        assert self.kappa0 is not None and self.eta_ref is not None
        return self.kappa0 * self.table(porosity) / self.table(self.eta_ref)

    def describe(self) -> dict[str, Any]:
        lo, hi = self.table.porosity_range
        return {
            "model": "table",
            "source": self.source,
            "units": self.units,
            "viscosity": self.viscosity,
            "relative": self.relative,
            "kappa0": self.kappa0,
            "eta_ref": self.eta_ref,
            "extrapolation": self.table.extrapolation,
            "tail_exponent": self.table.tail_exponent,
            "porosity_range": [lo, hi],
            "n_knots": int(self.table.porosity.size),
        }
