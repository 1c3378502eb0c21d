"""flowup: DEM sphere packings under load to deformation-dependent permeability.

Stages (one subpackage each): ``dem`` (LIGGGHTS packings), ``pore`` (voxel pore space),
``flow`` (MAC Stokes), ``upscale`` (Darcy averaging), ``fit`` (Carman-Kozeny fits and
look-up tables), ``biot`` (nonlinear 1D Biot model), ``report`` (figures and summary).
"""

__version__ = "0.1.0"
