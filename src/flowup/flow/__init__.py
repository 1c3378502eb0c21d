"""MAC Stokes flow on voxel pore spaces (stage ``flow``).

Public API
----------
:func:`solve_stokes`
    Inflow-driven solve along one axis (paper eq. 16), traction-free outlet.
:func:`solve_periodic`, :func:`permeability_periodic`, :func:`conductivity_column`
    Periodic homogenisation cell with a unit body force; full conductivity tensor; the
    column of one periodic solve.
:func:`cell_centred_velocity`
    Cell-centre velocity for viewing.
:func:`estimate_memory_bytes`, :func:`count_unknowns`
    Sizing before a large solve (``mem_limit_mb`` raises :class:`StokesMemoryError`).

Grid conventions are documented in :class:`StokesResult` and :mod:`flowup.flow.mac`;
the artifact I/O lives in :mod:`flowup.flow.io`; the design in ``docs/flow.md``.
"""

from flowup.flow.mac import WALL_TREATMENTS
from flowup.flow.solver import (
    SOLVER_DEFAULTS,
    StokesMemoryError,
    StokesResult,
    cell_centred_velocity,
    conductivity_column,
    count_unknowns,
    estimate_memory_bytes,
    permeability_periodic,
    solve_periodic,
    solve_stokes,
)

__all__ = [
    "SOLVER_DEFAULTS",
    "WALL_TREATMENTS",
    "StokesMemoryError",
    "StokesResult",
    "cell_centred_velocity",
    "conductivity_column",
    "count_unknowns",
    "estimate_memory_bytes",
    "permeability_periodic",
    "solve_periodic",
    "solve_stokes",
]
