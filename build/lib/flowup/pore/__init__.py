"""Pore stage (paper §3): rule-I voxelization, trim, inlet pad, connectivity.

Pure numerics in :mod:`~flowup.pore.voxelize` and :mod:`~flowup.pore.geometry`; artifacts
in :mod:`~flowup.pore.io`. See ``docs/pore.md`` for the decisions (voxel box, rounding,
dead ends).
"""

from flowup.pore.geometry import (
    AXIS_NAMES,
    DEAD_END_MODES,
    POROSITY_STEPS,
    Connectivity,
    FluidDomain,
    PoreGeometryError,
    axis_index,
    connect_sample,
    layer_cells,
    pad_inlet,
    pore_geometry,
    porosity,
    trim,
)
from flowup.pore.voxelize import VoxelGrid, round_half_up, voxel_grid, voxelize, voxelize_reference

__all__ = [
    "AXIS_NAMES",
    "DEAD_END_MODES",
    "POROSITY_STEPS",
    "Connectivity",
    "FluidDomain",
    "PoreGeometryError",
    "VoxelGrid",
    "axis_index",
    "connect_sample",
    "layer_cells",
    "pad_inlet",
    "pore_geometry",
    "porosity",
    "round_half_up",
    "trim",
    "voxel_grid",
    "voxelize",
    "voxelize_reference",
]
