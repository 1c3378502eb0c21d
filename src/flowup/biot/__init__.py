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

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job imports only what it uses
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.biot.analytic": ["terzaghi"],
    "flowup.biot.params": ["BiotParameters", "PicardOptions", "SourceTerm"],
    "flowup.biot.permeability": [
        "CarmanKozenyPermeability", "ConstantPermeability", "PermeabilityModel",
        "TablePermeability",
    ],
    "flowup.biot.solver": [
        "BiotResult", "assemble_three_field", "grid", "metrics", "simulate",
        "source_profile", "transmissibilities",
    ],
    "flowup.biot.study": ["Study", "StudyError", "load_study"],
})
