"""The small, permanent digest of a Stokes solve (issue 13: disk).

A full solution at the paper's size (200^3) is ~100 MB; the workflow keeps it only for
the snapshots named in ``flow.keep_fields`` and otherwise stores this summary: the means
the checks read, a pressure and flux profile along the flow axis, and the three mid-planes
the flow figures draw (docs/artifacts.md, "Disk").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flowup.flow.result import StokesResult


@dataclass(frozen=True)
class FlowSlice:
    """One plane of cells normal to ``normal`` at cell index ``index``.

    ``fluid`` (bool), ``speed`` (|u| of the cell-centred velocity, m/s) and ``pressure``
    (Pa, NaN outside the solved cells) have the shape of the grid without axis ``normal``
    (rows: the lower remaining axis).
    """

    normal: int
    index: int
    fluid: np.ndarray
    speed: np.ndarray
    pressure: np.ndarray


@dataclass(frozen=True)
class StokesSummary:
    """Digest of one Stokes solve.

    Attributes
    ----------
    axis : int
        Flow direction (0, 1, 2).
    shape : tuple of int
        Cells of the flow domain.
    voxel_size : tuple of 3 float
        m.
    viscosity : float
        Pa s.
    converged : bool
    residual : float
        Relative residual reached.
    iterations : int
    fluid_fraction : float
        Fraction of the domain's cells in the solved fluid (``StokesResult.fluid``).
    velocity_mean : numpy.ndarray
        (3,) m/s, superficial mean of the cell-centred velocity over the whole domain
        (solid cells count as zero).
    pressure_mean : float
        Pa, mean pressure over the solved cells.
    pressure_profile : numpy.ndarray
        (n_axis,) Pa, mean pressure over the solved cells of each cross-section normal to
        the flow axis (NaN where a section has none).
    flux_profile : numpy.ndarray
        (n_axis + 1,) m/s, superficial mean of the axial face velocity over each face plane
        normal to the flow axis (constant up to the solver tolerance: mass conservation).
    slices : dict of int to FlowSlice
        Mid-planes normal to x, y and z.
    """

    axis: int
    shape: tuple[int, int, int]
    voxel_size: tuple[float, float, float]
    viscosity: float
    converged: bool
    residual: float
    iterations: int
    fluid_fraction: float
    velocity_mean: np.ndarray
    pressure_mean: float
    pressure_profile: np.ndarray
    flux_profile: np.ndarray
    slices: dict[int, FlowSlice] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)


def _cell_centred(faces: tuple[np.ndarray, np.ndarray, np.ndarray], d: int) -> np.ndarray:
    f = np.asarray(faces[d], dtype=float)
    lo = [slice(None)] * 3
    hi = [slice(None)] * 3
    lo[d], hi[d] = slice(0, -1), slice(1, None)
    return 0.5 * (f[tuple(lo)] + f[tuple(hi)])


def summarize(result: StokesResult, attrs: dict[str, Any] | None = None) -> StokesSummary:
    """The :class:`StokesSummary` of a solve (pure; the result is not modified).

    Parameters
    ----------
    result : StokesResult
        A solve (pressure (nx, ny, nz) Pa, staggered face velocities m/s).
    attrs : dict, optional
        Extra root attributes carried along (e.g. ``origin``, ``load_kpa``).
    """
    fluid = np.asarray(result.fluid, dtype=bool)
    shape = fluid.shape
    axis = int(result.axis)
    pressure = np.asarray(result.pressure, dtype=float)
    cells = [_cell_centred(tuple(result.velocity), d) for d in range(3)]
    speed = np.sqrt(sum(c * c for c in cells))
    solved = fluid & np.isfinite(pressure)
    others = tuple(d for d in range(3) if d != axis)
    n_solved = solved.sum(axis=others)
    p_sum = np.where(solved, pressure, 0.0).sum(axis=others)
    with np.errstate(invalid="ignore", divide="ignore"):
        profile = np.where(n_solved > 0, p_sum / np.maximum(n_solved, 1), np.nan)
    flux = np.asarray(result.velocity[axis], dtype=float).mean(axis=others)
    slices = {}
    for normal in range(3):
        idx = shape[normal] // 2
        sl: list[Any] = [slice(None)] * 3
        sl[normal] = idx
        s = tuple(sl)
        slices[normal] = FlowSlice(
            normal=normal, index=idx, fluid=fluid[s].copy(), speed=speed[s].copy(),
            pressure=np.where(solved[s], pressure[s], np.nan),
        )
    return StokesSummary(
        axis=axis,
        shape=(int(shape[0]), int(shape[1]), int(shape[2])),
        voxel_size=tuple(float(h) for h in np.broadcast_to(result.voxel_size, (3,))),
        viscosity=float(result.viscosity),
        converged=bool(result.converged),
        residual=float(result.residual),
        iterations=int(result.iterations),
        fluid_fraction=float(fluid.mean()) if fluid.size else float("nan"),
        velocity_mean=np.array([float(c.mean()) for c in cells]),
        pressure_mean=float(pressure[solved].mean()) if solved.any() else float("nan"),
        pressure_profile=profile,
        flux_profile=flux,
        slices=slices,
        attrs=dict(attrs or {}),
    )
