"""Conversion of conductivities to the units of the paper's tables.

flowup keeps every conductivity in SI, ``K`` in m^2/(Pa s) (``K = kappa / viscosity``).
The paper (§5.4) reports ``K`` in Pa^-1 s^-1 cm^2 for a geometry scaled so that the edge
of the voxel box is ``L = 1 cm`` and the fluid viscosity is ``mu = 1 Pa s``.  Because
``K`` scales with length^2 (§5.3.3: ``K~ = c^2 K`` for a geometry scaled by ``c``) and with
``1/viscosity`` (§5.3.2), a conductivity computed for a box of edge ``box_length`` [m]
with viscosity ``viscosity`` [Pa s] converts as

    K_paper [cm^2/(Pa s)] = K_SI * (0.01 m / box_length)^2 * (viscosity / 1 Pa s) * 1e4

(the last factor is m^2 -> cm^2).  This module is the only place that conversion lives.

The workflow compares *physically*: flowup's default radii are the paper's (about 12 000
of them fill the paper's 1 cm box), so a packing in a smaller box (the quick profile) is the
same material and is compared with ``box_length = PAPER_BOX_LENGTH``, i.e.
``K_paper = 1e4 K_SI viscosity``. Rescaling a small box to 1 cm (``box_length`` = the case's
box) would inflate its grains and K by ``(0.01 / box_length)^2``; the argument stays for
geometries given in arbitrary length units.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

#: Edge of the box in the paper's scaling (1 cm), in m.
PAPER_BOX_LENGTH = 1.0e-2
#: Viscosity of the paper's scaling, in Pa s.
PAPER_VISCOSITY = 1.0
#: Unit string of the paper's conductivities.
PAPER_UNITS = "cm^2/(Pa s)"
#: Unit string of SI conductivities.
SI_UNITS = "m^2/(Pa s)"
_M2_TO_CM2 = 1.0e4


def _factor(box_length: float, viscosity: float) -> float:
    if not (np.isfinite(box_length) and box_length > 0):
        raise ValueError(f"box_length must be a positive length in m, got {box_length!r}")
    if not (np.isfinite(viscosity) and viscosity > 0):
        raise ValueError(f"viscosity must be positive (Pa s), got {viscosity!r}")
    return (PAPER_BOX_LENGTH / box_length) ** 2 * (viscosity / PAPER_VISCOSITY) * _M2_TO_CM2


def to_paper_units(K: ArrayLike, box_length: float, viscosity: float) -> np.ndarray:
    """Convert SI conductivities to the paper's Pa^-1 s^-1 cm^2 at ``L = 1 cm``, ``mu = 1``.

    Parameters
    ----------
    K : array_like
        Conductivity in m^2/(Pa s), computed for a box of edge ``box_length`` with fluid
        viscosity ``viscosity``.
    box_length : float
        Edge of the (cubic) voxel box the conductivity was computed on, in m.
    viscosity : float
        Fluid viscosity used in the Stokes solve, in Pa s.

    Returns
    -------
    numpy.ndarray
        Conductivity in cm^2/(Pa s) of the geometry rescaled to ``L = 1 cm``, ``mu = 1 Pa s``.
    """
    return np.asarray(K, dtype=float) * _factor(box_length, viscosity)


def from_paper_units(K_paper: ArrayLike, box_length: float, viscosity: float) -> np.ndarray:
    """Inverse of :func:`to_paper_units` (cm^2/(Pa s) at 1 cm, 1 Pa s -> m^2/(Pa s))."""
    return np.asarray(K_paper, dtype=float) / _factor(box_length, viscosity)
