"""Upscaling stage (paper §5): inset, bisection, Darcy's law -> conductivity tensor K.

Pure numerics in :mod:`~flowup.upscale.darcy`, the K artifact in :mod:`~flowup.upscale.io`.
Unit conversion to the paper's tables: :func:`flowup.fit.units.to_paper_units` (re-exported
here; it is the only implementation). Decisions in ``docs/upscale.md``.
"""

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job imports only what it uses
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.fit.units": ["to_paper_units"],
    "flowup.upscale.darcy": [
        "Conductivity", "DarcyAverages", "SolveFields", "Upscaled", "UpscaleError",
        "bisect", "cell_velocity", "conductivity", "darcy_averages", "inset_box",
        "inset_cells", "upscale",
    ],
})
