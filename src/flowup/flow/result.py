"""The result of a MAC Stokes solve (:class:`StokesResult`).

Apart from the solver so that readers of flow artifacts (:mod:`flowup.flow.io`, the
upscaling, the report) import numpy only, not the solver's scipy and pyamg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class StokesResult:
    """Solution of one MAC Stokes solve, in SI units.

    Conventions: cell ``(i, j, k)`` spans ``[i h, (i+1) h] x ...``; component ``d`` of the
    velocity is stored on the faces normal to ``d``, face ``m`` along ``d`` (at coordinate
    ``m h``) separating cell ``m-1`` from cell ``m``, so cell ``i`` owns faces ``i`` (low)
    and ``i+1`` (high). Inflow mode: the inlet is face 0 along ``axis`` (carrying the
    Dirichlet profile), the outlet the last face ``n_axis``. Periodic mode: face ``n_d`` is
    a copy of face 0.

    Attributes
    ----------
    pressure : numpy.ndarray, shape (nx, ny, nz)
        Cell-centre pressure [Pa]; NaN in solid cells and in fluid cells that carry no
        unknowns (not connected to the outlet). Inflow mode: the traction-free outlet
        fixes the level (p ~ 0 near the outlet). Periodic mode: the periodic part of the
        pressure, mean zero over each connected fluid component.
    velocity : tuple of 3 numpy.ndarray
        Staggered velocity [m/s], shapes (nx+1, ny, nz), (nx, ny+1, nz), (nx, ny, nz+1);
        zero on faces that are not unknowns (walls, solid).
    fluid : numpy.ndarray of bool
        Cells of the solved fluid: those that carried unknowns and the flux-free dead-end
        cells taken out exactly (:class:`flowup.flow.mac.DeadEnds`; their pressure is
        recovered, their faces carry zero).
    axis : int
        Flow direction (inflow mode) or body-force direction (periodic mode).
    periodic : bool
        True for a periodic homogenisation cell.
    driving : float
        Peak inflow velocity [m/s] (inflow mode) or body force [Pa/m] (periodic mode).
    voxel_size : tuple of 3 float
        Cell edges ``(h_x, h_y, h_z)`` [m] (equal for cubic voxels).
    viscosity : float
        Dynamic viscosity [Pa s].
    iterations : int
        Krylov iterations over all attempts.
    residual : float
        True relative residual ``||b - K x|| / ||b||`` of the dimensionless system.
    converged : bool
        ``residual <= tol``.
    seconds : float
        Wall time of assembly, setup and solve.
    residual_history : numpy.ndarray
        Relative residual per iteration (recurrence estimates; true values at checks).
    method : str
        What produced the returned solution.
    n_unknowns : int
        Velocity plus pressure unknowns of the Krylov system (the decoupled velocity
        unknowns that the assembly solves for exactly, :class:`flowup.flow.mac.Eliminated`,
        and the dead-end cells and faces, :class:`flowup.flow.mac.DeadEnds`, not
        counted).
    peak_memory_mb : float
        Peak resident memory of the process during the solve [MB] (NaN if unmeasured).
    setup_seconds : float
        Preconditioner setup time [s].
    attempts : tuple of str
        One line per attempt (method, iterations, residual).
    timings : dict
        Wall times [s]: ``assembly``, ``setup`` (preconditioner), ``krylov`` (iterations
        of all attempts), ``direct`` (SuperLU fallback, if run).
    """

    pressure: np.ndarray
    velocity: tuple[np.ndarray, np.ndarray, np.ndarray]
    fluid: np.ndarray
    axis: int
    periodic: bool
    driving: float
    voxel_size: tuple[float, float, float]
    viscosity: float
    iterations: int
    residual: float
    converged: bool
    seconds: float
    residual_history: np.ndarray
    method: str
    n_unknowns: int
    peak_memory_mb: float = float("nan")
    setup_seconds: float = 0.0
    attempts: tuple[str, ...] = field(default_factory=tuple)
    timings: dict = field(default_factory=dict)
