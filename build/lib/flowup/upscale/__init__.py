"""Upscaling stage (paper §5): inset, bisection, Darcy's law -> conductivity tensor K.

Pure numerics in :mod:`~flowup.upscale.darcy`, the K artifact in :mod:`~flowup.upscale.io`.
Unit conversion to the paper's tables: :func:`flowup.fit.units.to_paper_units` (re-exported
here; it is the only implementation). Decisions in ``docs/upscale.md``.
"""

from flowup.fit.units import to_paper_units
from flowup.upscale.darcy import (
    Conductivity,
    DarcyAverages,
    SolveFields,
    Upscaled,
    UpscaleError,
    bisect,
    cell_velocity,
    conductivity,
    darcy_averages,
    inset_box,
    inset_cells,
    upscale,
)

__all__ = [
    "Conductivity",
    "DarcyAverages",
    "SolveFields",
    "UpscaleError",
    "Upscaled",
    "bisect",
    "cell_velocity",
    "conductivity",
    "darcy_averages",
    "inset_box",
    "inset_cells",
    "to_paper_units",
    "upscale",
]
