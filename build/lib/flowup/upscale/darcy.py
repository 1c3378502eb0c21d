"""Darcy upscaling of Stokes solves to the conductivity tensor (paper §5.1-5.2).

For each solve ``i`` (flow driven along axis ``i``):

* restrict to the **inset box** (eq. 17): the trimmed sample box shrunk by
  ``r_d = round(p3 * S_d)`` cells on both faces of every axis ``d`` (``S_d`` cells of the
  trimmed sample along ``d``; the inlet pad is never part of it). Eq. 17 as printed,
  ``[p3 p1 L, (1 - p3)(1 - p1) L]^3``, is not symmetric and even reaches outside the
  trimmed box at the low end; we read it as "inset the trimmed box by the fraction p3 of
  its size on each face" (``docs/upscale.md``). The same box is used for all solves.
* **pressure gradient** (eq. 19a): for each axis ``m`` bisect the inset perpendicular to
  ``m`` into ``L_m`` (first ``floor(n_m/2)`` cells) and ``R_m`` (the rest);
  ``grad_m = (<P>_R - <P>_L) / dX_m`` with ``<P>`` the mean over the *fluid* cells of a
  half (pressure has no meaning in the solid) and ``dX_m = n_m h_m / 2`` the distance
  between the centroids of the two halves (exact for odd ``n_m`` too).
* **velocity** (eq. 19b): the staggered face velocities are averaged to cell centres
  (``(u_lo + u_hi)/2``), extended by 0 into the solid and averaged over the *whole* inset
  volume: the superficial (Darcy) velocity. All cells have the same volume
  ``h_x h_y h_z`` (also with per-axis spacing), so the volume average is the cell mean.

Darcy's law ``v = -K grad p`` (eq. 18) for the three solves, ``V = -K G`` with the columns
``V[:, i] = v^(i)``, ``G[:, i] = grad p^(i)``, gives the **full tensor** ``K = -V G^-1``
(eq. 20; the paper drops the sign). The paper's diagonal is
``K_ii = -v_i^(i) / grad_i p^(i)``. Units: with ``P`` in Pa, ``U`` in m/s, ``h`` in m,
``K`` is in m^2/(Pa s) (= permeability / viscosity).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flowup.pore.voxelize import edges, round_half_up


class UpscaleError(ValueError):
    """The solves cannot be upscaled (inconsistent shapes, empty inset halves, ...)."""


def inset_cells(sample_shape: Sequence[int], inset: float) -> tuple[int, int, int]:
    """Cells removed from each face per axis: ``round(p3 * S_d)`` (halves up)."""
    if not 0 <= inset < 0.5:
        raise ValueError(f"inset must be in [0, 0.5), got {inset}")
    cells = tuple(round_half_up(inset * int(s)) for s in sample_shape)
    for d, (s, r) in enumerate(zip(sample_shape, cells, strict=True)):
        if int(s) - 2 * r < 2:
            raise UpscaleError(
                f"inset {inset} leaves {int(s) - 2 * r} cells along axis {d} of a sample of "
                f"{int(s)} cells; need at least 2 to bisect"
            )
    return cells  # type: ignore[return-value]


def inset_box(sample_shape: Sequence[int], inset: float) -> tuple[slice, slice, slice]:
    """The inset box (eq. 17, as interpreted in the module doc) in sample indices."""
    cells = inset_cells(sample_shape, inset)
    return tuple(slice(r, int(s) - r) for s, r in zip(sample_shape, cells, strict=True))  # type: ignore[return-value]


def bisect(n: int) -> tuple[slice, slice, float]:
    """Halves ``[0, n//2)``, ``[n//2, n)`` of ``n`` cells and their centroid distance (cells)."""
    if n < 2:
        raise UpscaleError(f"cannot bisect {n} cell(s)")
    k = n // 2
    # centroids at k/2 and k + (n-k)/2: distance n/2 whatever the parity
    return slice(0, k), slice(k, n), n / 2.0


def cell_velocity(velocity: Sequence[np.ndarray]) -> np.ndarray:
    """Cell-centre velocity ``(3, nx, ny, nz)`` from the staggered face arrays.

    ``velocity[d]`` has ``n_d + 1`` faces along ``d``; the cell value is the mean of the
    cell's two faces normal to ``d``.
    """
    if len(velocity) != 3:
        raise UpscaleError(f"need 3 staggered velocity arrays, got {len(velocity)}")
    out = []
    for d, u in enumerate(velocity):
        u = np.asarray(u, dtype=float)
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[d], hi[d] = slice(0, -1), slice(1, None)
        out.append(0.5 * (u[tuple(lo)] + u[tuple(hi)]))
    shapes = {c.shape for c in out}
    if len(shapes) != 1:
        raise UpscaleError(f"staggered velocity arrays have inconsistent shapes {shapes}")
    return np.stack(out)


@dataclass(frozen=True)
class DarcyAverages:
    """Averages of one solve over the inset box (eq. 19).

    Attributes
    ----------
    axis : int
        Flow axis of the solve.
    velocity : numpy.ndarray, shape (3,)
        Superficial mean velocity ``v^(i)``, m/s.
    pressure_gradient : numpy.ndarray, shape (3,)
        ``grad_h p^(i)``, Pa/m.
    half_means : numpy.ndarray, shape (3, 2)
        ``<P>_L``, ``<P>_R`` per bisection axis, Pa.
    centroid_distance : numpy.ndarray, shape (3,)
        ``dX_m``, m.
    fluid_fraction : float
        Fluid fraction of the inset box.
    """

    axis: int
    velocity: np.ndarray
    pressure_gradient: np.ndarray
    half_means: np.ndarray
    centroid_distance: np.ndarray
    fluid_fraction: float


def darcy_averages(
    pressure: np.ndarray,
    velocity: Sequence[np.ndarray],
    fluid: np.ndarray,
    voxel_size: float | tuple[float, float, float],
    box: tuple[slice, slice, slice],
    axis: int = -1,
) -> DarcyAverages:
    """Eq. 19 over ``box`` (index of the inset in the arrays' own grid).

    Parameters
    ----------
    pressure : numpy.ndarray, shape (nx, ny, nz)
        Cell pressure, Pa (values in solid cells are ignored).
    velocity : sequence of 3 numpy.ndarray
        Staggered face velocities, m/s, shapes ``(nx+1, ny, nz)``, ``(nx, ny+1, nz)``,
        ``(nx, ny, nz+1)``.
    fluid : numpy.ndarray of bool, shape (nx, ny, nz)
        Fluid cells of the domain the solve used.
    voxel_size : float or tuple of 3 float
        Cell edge ``h``, or the edges ``(h_x, h_y, h_z)``, m.
    box : tuple of slice
        The inset box in the grid of the arrays.
    axis : int
        Flow axis of the solve (metadata only).
    """
    p = np.asarray(pressure, dtype=float)
    f = np.asarray(fluid, dtype=bool)
    h = edges(voxel_size)
    if p.shape != f.shape or p.ndim != 3:
        raise UpscaleError(f"pressure {p.shape} and fluid {f.shape} must be equal 3D shapes")
    uc = cell_velocity(velocity)
    if uc.shape[1:] != p.shape:
        raise UpscaleError(f"velocity cells {uc.shape[1:]} do not match pressure {p.shape}")
    pb, fb, ub = p[box], f[box], uc[(slice(None), *box)]
    if pb.size == 0:
        raise UpscaleError(f"inset box {box} is empty in a grid of {p.shape}")
    ub = np.where(fb[None], ub, 0.0)  # U extended by 0 into the solid (paper §4.1)
    if not np.all(np.isfinite(ub)):
        raise UpscaleError("velocity has non-finite values in the fluid of the inset")
    v = ub.reshape(3, -1).mean(axis=1)
    use = fb & np.isfinite(pb)
    grad = np.empty(3)
    halves = np.empty((3, 2))
    dist = np.empty(3)
    for m in range(3):
        left, right, dcells = bisect(pb.shape[m])
        means = []
        for half in (left, right):
            sl = [slice(None)] * 3
            sl[m] = half
            sel = use[tuple(sl)]
            if not sel.any():
                raise UpscaleError(
                    f"a half of the inset bisected along axis {m} has no fluid cell"
                )
            means.append(float(pb[tuple(sl)][sel].mean()))
        halves[m] = means
        dist[m] = dcells * h[m]
        grad[m] = (means[1] - means[0]) / dist[m]
    return DarcyAverages(
        axis=int(axis),
        velocity=v,
        pressure_gradient=grad,
        half_means=halves,
        centroid_distance=dist,
        fluid_fraction=float(fb.mean()),
    )


@dataclass(frozen=True)
class Conductivity:
    """Upscaled conductivity (eq. 20).

    Attributes
    ----------
    K : numpy.ndarray, shape (3, 3)
        Full tensor ``-V G^-1``, m^2/(Pa s), when all three axes were solved; otherwise NaN
        except the diagonal entries of the solved axes (= ``K_diag``).
    K_diag : numpy.ndarray, shape (3,)
        The paper's ``K_ii = -v_i^(i) / grad_i p^(i)``; NaN for axes not solved.
    velocity : numpy.ndarray, shape (3, 3)
        ``V[j, i] = v_j^(i)``, m/s (NaN columns for axes not solved).
    pressure_gradient : numpy.ndarray, shape (3, 3)
        ``G[m, i] = grad_m p^(i)``, Pa/m.
    axes : tuple of int
        Solved axes.
    asymmetry : float
        ``|K - K^T| / |K|`` (Frobenius), NaN unless the full tensor exists.
    condition : float
        Condition number of ``G`` (NaN unless the full tensor exists).
    """

    K: np.ndarray
    K_diag: np.ndarray
    velocity: np.ndarray
    pressure_gradient: np.ndarray
    axes: tuple[int, ...]
    asymmetry: float
    condition: float


def conductivity(averages: Mapping[int, DarcyAverages] | Sequence[DarcyAverages]) -> Conductivity:
    """Solve eq. 20 for ``K`` from the averages of one to three solves (keyed by axis)."""
    items = dict(averages) if isinstance(averages, Mapping) else {a.axis: a for a in averages}
    if not items:
        raise UpscaleError("no solve to upscale")
    if any(a not in (0, 1, 2) for a in items):
        raise UpscaleError(f"axes must be 0, 1, 2; got {sorted(items)}")
    V = np.full((3, 3), np.nan)
    G = np.full((3, 3), np.nan)
    for i, avg in items.items():
        V[:, i] = avg.velocity
        G[:, i] = avg.pressure_gradient
    axes = tuple(sorted(items))
    diag = np.full(3, np.nan)
    for i in axes:
        diag[i] = -V[i, i] / G[i, i] if G[i, i] != 0 else np.nan
    K = np.full((3, 3), np.nan)
    asym = cond = float("nan")
    if len(axes) == 3:
        cond = float(np.linalg.cond(G))
        if np.isfinite(cond) and cond < 1e12:
            # K G = -V  <=>  G^T K^T = -V^T
            K = np.linalg.solve(G.T, -V.T).T
            norm = np.linalg.norm(K)
            asym = float(np.linalg.norm(K - K.T) / norm) if norm > 0 else float("nan")
    else:
        K[list(axes), list(axes)] = diag[list(axes)]
    return Conductivity(K=K, K_diag=diag, velocity=V, pressure_gradient=G, axes=axes,
                        asymmetry=asym, condition=cond)


@dataclass(frozen=True)
class SolveFields:
    """One Stokes solve on its padded domain, as the upscaling needs it.

    Attributes
    ----------
    pressure : numpy.ndarray
        Cell pressure, Pa.
    velocity : tuple of numpy.ndarray
        Staggered face velocities, m/s.
    fluid : numpy.ndarray of bool
        Fluid cells of the domain.
    axis : int
        Flow axis; the domain carries ``pad_cells`` layers before the sample along it.
    voxel_size : tuple of 3 float
        Cell edges ``(h_x, h_y, h_z)``, m (a single number: cubes).
    pad_cells : int
        Inlet pad layers (not part of the sample).
    """

    pressure: np.ndarray
    velocity: tuple[np.ndarray, np.ndarray, np.ndarray]
    fluid: np.ndarray
    axis: int
    voxel_size: tuple[float, float, float]
    pad_cells: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "voxel_size", edges(self.voxel_size))

    @property
    def sample_shape(self) -> tuple[int, int, int]:
        s = list(np.shape(self.fluid))
        s[self.axis] -= int(self.pad_cells)
        return tuple(s)  # type: ignore[return-value]


@dataclass(frozen=True)
class Upscaled:
    """Result of :func:`upscale`: the conductivity plus the per-solve averages and box."""

    conductivity: Conductivity
    averages: dict[int, DarcyAverages]
    inset_box: tuple[slice, slice, slice]
    sample_shape: tuple[int, int, int]
    voxel_size: tuple[float, float, float]

    @property
    def K(self) -> np.ndarray:
        return self.conductivity.K

    @property
    def K_diag(self) -> np.ndarray:
        return self.conductivity.K_diag


def upscale(solves: Iterable[SolveFields], inset: float = 0.09) -> Upscaled:
    """Inset, bisect and average every solve, then solve eq. 20 (the whole §5.1-5.2).

    Parameters
    ----------
    solves : iterable of SolveFields
        One to three solves along distinct axes of the same sample. Consumed once and in
        order, so a generator that reads one solve at a time keeps only one in memory.
    inset : float
        ``p3`` (``upscale.inset``).

    Examples
    --------
    The 16 x 8 x 8 duct of :func:`flowup.flow.solve_stokes` upscaled without inset: K_xx
    is 6.5 % above the fully developed duct, 0.0351443 (8 h)^2 / mu. That is mostly the
    8-cell MAC discretisation (the periodic 8-cell duct is +5.9 %), the rest the entrance
    region of the inflow profile; only K_xx is determined by one solve:

    >>> import numpy as np
    >>> from flowup.flow import solve_stokes
    >>> fluid = np.ones((16, 8, 8), dtype=bool)
    >>> r = solve_stokes(fluid, 0, voxel_size=1e-5, viscosity=1e-3, inflow_velocity=1e-3)
    >>> up = upscale([SolveFields(r.pressure, r.velocity, fluid, axis=0, voxel_size=1e-5)],
    ...              inset=0.0)
    >>> round(float(up.K_diag[0] / (0.0351443 * (8e-5) ** 2 / 1e-3)), 3)
    1.065
    >>> bool(np.isnan(up.K_diag[1]))
    True
    """
    def averages(s: SolveFields, box: tuple[slice, slice, slice]) -> DarcyAverages:
        # the sample's inset box in the padded domain: shifted by the pad along the axis
        dom = list(box)
        sl = dom[s.axis]
        dom[s.axis] = slice(sl.start + s.pad_cells, sl.stop + s.pad_cells)
        return darcy_averages(s.pressure, s.velocity, s.fluid, s.voxel_size, tuple(dom),
                              axis=s.axis)

    return upscale_solves(solves, lambda s: inset_box(s.sample_shape, inset), averages)


def upscale_solves(
    solves: Iterable[SolveFields],
    box_of: Callable[[SolveFields], tuple[slice, slice, slice]],
    averages_of: Callable[[SolveFields, tuple[slice, slice, slice]], DarcyAverages],
) -> Upscaled:
    """The loop shared by the upscaling formulas: check that the solves share one sample
    and voxel size along distinct axes, average each with ``averages_of(solve, box)``
    (``box = box_of(first solve)``) and solve for the tensor."""
    avgs: dict[int, DarcyAverages] = {}
    sample_shape: tuple[int, int, int] | None = None
    h: tuple[float, float, float] | None = None
    box: tuple[slice, slice, slice] | None = None
    for s in solves:
        if s.axis in avgs:
            raise UpscaleError(f"solves along repeated axes: {s.axis} twice")
        if sample_shape is None:
            sample_shape, h = s.sample_shape, edges(s.voxel_size)
            box = box_of(s)
        elif s.sample_shape != sample_shape:
            raise UpscaleError(
                f"the solves' samples differ in shape: {sample_shape} and {s.sample_shape}"
            )
        elif edges(s.voxel_size) != h:
            raise UpscaleError(f"the solves use different voxel sizes: {h} and {s.voxel_size}")
        avgs[s.axis] = averages_of(s, box)
    if sample_shape is None or box is None or h is None:
        raise UpscaleError("no solve to upscale")
    return Upscaled(
        conductivity=conductivity(avgs),
        averages=avgs,
        inset_box=box,
        sample_shape=sample_shape,
        voxel_size=h,
    )
