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

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job that reads flow artifacts needs no solver
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.flow.mac": ["WALL_TREATMENTS"],
    "flowup.flow.result": ["StokesResult"],
    "flowup.flow.solver": [
        "SOLVER_DEFAULTS",
        "StokesMemoryError",
        "cell_centred_velocity",
        "conductivity_column",
        "count_unknowns",
        "estimate_memory_bytes",
        "permeability_periodic",
        "solve_periodic",
        "solve_stokes",
    ],
})
