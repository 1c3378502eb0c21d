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

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job imports only what it uses
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.dem.deck": [
        "DeckError", "data_file", "deck_params", "rayleigh_time", "render_deck",
        "wall_plates",
    ],
    "flowup.dem.geometry": [
        "coordination_number", "lens_volume", "monte_carlo_solid_fraction", "porosity",
        "solid_volume",
    ],
    "flowup.dem.liggghts": [
        "LiggghtsError", "check_log", "parse_state", "parse_thermo", "read_dump",
        "run_deck",
    ],
    "flowup.dem.packing": [
        "Packing", "generate_packing", "loglinear_cdf", "loglinear_radii",
    ],
    "flowup.dem.removal": ["nested_removal_sets"],
    "flowup.dem.snapshot": ["Snapshot", "read_snapshot", "write_snapshot"],
    "flowup.dem.stage": [
        "DemError", "prepare", "remove_spheres", "run_level", "write_packing",
        "write_removal_sets",
    ],
})
