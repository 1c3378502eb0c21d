"""DEM stage (paper §2): LIGGGHTS packings under oedometric load.

Public API
----------
Packing (pure): :func:`generate_packing`, :func:`loglinear_radii`, :func:`loglinear_cdf`.
Geometry (pure): :func:`solid_volume`, :func:`porosity`, :func:`coordination_number`,
:func:`lens_volume`, :func:`monte_carlo_solid_fraction`.
Decks: :func:`deck_params`, :func:`render_deck`, :func:`wall_plates`, :func:`data_file`,
:func:`rayleigh_time`.
LIGGGHTS: :func:`run_deck`, :func:`check_log`, :func:`parse_thermo`, :func:`parse_state`,
:func:`read_dump`, :class:`LiggghtsError`.
Snapshots: :class:`Snapshot`, :func:`write_snapshot`, :func:`read_snapshot`.
Removal (pure): :func:`nested_removal_sets`.
Stage targets (I/O): :func:`write_packing`, :func:`prepare`, :func:`run_level`,
:func:`write_removal_sets`, :func:`remove_spheres`.
"""

from flowup.dem.deck import (
    DeckError,
    data_file,
    deck_params,
    rayleigh_time,
    render_deck,
    wall_plates,
)
from flowup.dem.geometry import (
    coordination_number,
    lens_volume,
    monte_carlo_solid_fraction,
    porosity,
    solid_volume,
)
from flowup.dem.liggghts import (
    LiggghtsError,
    check_log,
    parse_state,
    parse_thermo,
    read_dump,
    run_deck,
)
from flowup.dem.packing import Packing, generate_packing, loglinear_cdf, loglinear_radii
from flowup.dem.removal import nested_removal_sets
from flowup.dem.snapshot import Snapshot, read_snapshot, write_snapshot
from flowup.dem.stage import (
    DemError,
    prepare,
    remove_spheres,
    run_level,
    write_packing,
    write_removal_sets,
)

__all__ = [
    "DeckError", "DemError", "LiggghtsError", "Packing", "Snapshot", "check_log",
    "coordination_number", "data_file", "deck_params", "generate_packing", "lens_volume",
    "loglinear_cdf", "loglinear_radii", "monte_carlo_solid_fraction", "nested_removal_sets",
    "parse_state", "parse_thermo", "porosity", "prepare", "rayleigh_time", "read_dump",
    "read_snapshot", "remove_spheres", "render_deck", "run_deck", "run_level", "solid_volume",
    "wall_plates", "write_packing", "write_removal_sets", "write_snapshot",
]
