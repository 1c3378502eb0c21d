"""Biot stage: 1D nonlinear Biot model with porosity-dependent permeability (paper §6).

Public API
----------
BiotParameters, SourceTerm, PicardOptions          problem data (SI units)
ConstantPermeability, CarmanKozenyPermeability,
TablePermeability                                  kappa(eta) models [m^2]
simulate(params, permeability, times_to_store=(), store_every=None, picard=None,
         method="banded") -> BiotResult
metrics(result, at=None) -> dict                   Table 3 quantities (mm, kPa, T_eq)
load_study(yaml_path_or_dict) -> Study             YAML study files (docs/biot.md)
terzaghi(...)                                       series solution for verification

I/O lives in :mod:`flowup.biot.io` (``write_result``, ``read_result``).
"""

from flowup.biot.analytic import terzaghi
from flowup.biot.params import BiotParameters, PicardOptions, SourceTerm
from flowup.biot.permeability import (
    CarmanKozenyPermeability,
    ConstantPermeability,
    PermeabilityModel,
    TablePermeability,
)
from flowup.biot.solver import (
    BiotResult,
    assemble_three_field,
    grid,
    metrics,
    simulate,
    source_profile,
    transmissibilities,
)
from flowup.biot.study import Study, StudyError, load_study

__all__ = [
    "BiotParameters",
    "BiotResult",
    "CarmanKozenyPermeability",
    "ConstantPermeability",
    "PermeabilityModel",
    "PicardOptions",
    "SourceTerm",
    "Study",
    "StudyError",
    "TablePermeability",
    "assemble_three_field",
    "grid",
    "load_study",
    "metrics",
    "simulate",
    "source_profile",
    "terzaghi",
    "transmissibilities",
]
