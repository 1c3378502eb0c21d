"""HybGe-Flow3D's upscaling formula (``upscale.formula: hybge-flow3d``).

Transcribed from ``compute_averages_{x,y,z}`` and ``compute_permeability_*`` of
numsol/HybGe-Flow3D (``src/multiscale/flow/multiscale_flow.cpp``; the same in
costat/HybGe-Flow3D-1.0.0, ``computeAveragesX`` ... in ``src/hgfPP.cpp``), the code
that produced the paper's conductivities. For one solve and one component ``m``:

* **domain** = the whole grid the solver was given: the trimmed sample *with* its inlet
  pad (and after the clean-up, :mod:`flowup.pore.cleanup`), extent ``L_d = n_d h``;
* **inset**: ``(r L_d, (1 - r) L_d)`` on every axis, ``r = upscale.inset`` (0.09 in the
  source), of the *padded* domain (strict inequalities on face-centre coordinates);
* **faces**: the MAC faces normal to ``m`` whose two neighbouring cells are both fluid
  (pressure cells; faces on the domain boundary have one neighbour and never count),
  whose centre lies inside the inset;
* ``V_m`` = mean of ``u_m`` over those faces (an *interstitial* face average, not a
  volume average with zero in the solid);
* ``P1`` / ``P2`` = mean over the faces below / at-or-above the inset's mid-plane along
  ``m`` of the face pressure ``(p_left + p_right) / 2``;
* ``G_m = (P1 - P2) / dX`` with ``dX = ((1 - r) L_m - r L_m) / 2``, half the inset length;
* ``phi`` = fluid cells / all cells of the domain (``n_void / n_voxels``, pad included);
* ``K_mm = phi V_m / G_m`` (``compute_permeability_x/y/z``). Viscosity 1 there; here
  ``K`` is in m^2/(Pa s) = permeability / viscosity, as flowup's eq. 19.
* The tensor here is Darcy's ``K = phi V G^-1`` from the nine averages of the three
  solves. The source's 9x9 system (``compute_permeability_tensor``) amounts to
  ``K G = V^T`` (its right-hand side pairs the gradients of solve ``r`` with component
  ``r`` of solve ``b``); the diagonal agrees to first order, the off-diagonals are
  transposed (docs/upscale.md §10.3).

The result is expressed in flowup's :class:`~flowup.upscale.darcy.DarcyAverages` with
``velocity = phi V`` and ``pressure_gradient = -G``, so that
:func:`~flowup.upscale.darcy.conductivity` (``K = -V G^-1``, diagonal ``-V_ii/G_ii``)
gives exactly the source's values.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from flowup.pore.voxelize import edges
from flowup.upscale.darcy import (
    DarcyAverages,
    SolveFields,
    Upscaled,
    UpscaleError,
    upscale_solves,
)

#: values of ``upscale.formula``
FORMULAS = ("eq19", "hybge-flow3d")


def _sl(axis: int, s: slice) -> tuple[slice, ...]:
    out = [slice(None)] * 3
    out[axis] = s
    return tuple(out)


def inset_mask(n: int, inset: float, faces: bool) -> np.ndarray:
    """Positions strictly inside ``(r n, (1 - r) n)`` (cell units): face coordinates
    ``k`` (``faces=True``, ``n + 1`` entries) or cell centres ``j + 1/2``."""
    x = np.arange(n + 1, dtype=float) if faces else np.arange(n, dtype=float) + 0.5
    lo, hi = inset * n, n - inset * n
    return (x > lo) & (x < hi)


def hybge_averages(
    pressure: np.ndarray,
    velocity: Sequence[np.ndarray],
    fluid: np.ndarray,
    voxel_size: float | tuple[float, float, float],
    inset: float = 0.09,
    axis: int = -1,
) -> DarcyAverages:
    """HybGe-Flow3D's averages of one solve (module doc), as :class:`DarcyAverages`.

    Parameters
    ----------
    pressure : numpy.ndarray, shape (nx, ny, nz)
        Cell pressure, Pa (NaN or any value in solid cells; NaN cells are inactive).
    velocity : sequence of 3 numpy.ndarray
        Staggered face velocities, m/s, shapes ``(nx+1, ny, nz)``, ``(nx, ny+1, nz)``,
        ``(nx, ny, nz+1)``.
    fluid : numpy.ndarray of bool, shape (nx, ny, nz)
        The whole domain of the solve (pad included).
    voxel_size : float or tuple of 3 float
        Cell edge ``h``, or the edges ``(h_x, h_y, h_z)``, m.
    inset : float
        ``r`` (``upscale.inset``), fraction of the padded domain cut from every face.
    axis : int
        Flow axis of the solve (metadata only).

    Returns
    -------
    DarcyAverages
        ``velocity = phi V`` [m/s], ``pressure_gradient = -G`` [Pa/m], ``half_means`` =
        ``(P1, P2)`` per component [Pa], ``centroid_distance`` = ``dX`` [m],
        ``fluid_fraction`` = ``phi`` (whole domain).
    """
    p = np.asarray(pressure, dtype=float)
    f = np.asarray(fluid, dtype=bool)
    if p.shape != f.shape or p.ndim != 3:
        raise UpscaleError(f"pressure {p.shape} and fluid {f.shape} must be equal 3D shapes")
    if not 0 <= inset < 0.5:
        raise UpscaleError(f"inset must be in [0, 0.5), got {inset}")
    h = edges(voxel_size)
    active = f & np.isfinite(p)
    phi = float(np.count_nonzero(f)) / f.size
    vel = np.empty(3)
    grad = np.empty(3)
    halves = np.empty((3, 2))
    dist = np.empty(3)
    for m in range(3):
        u = np.asarray(velocity[m], dtype=float)
        n_m = p.shape[m]
        want = list(p.shape)
        want[m] += 1
        if list(u.shape) != want:
            raise UpscaleError(f"velocity[{m}] has shape {u.shape}, expected {tuple(want)}")
        # interior faces 1..n_m-1 of component m and their two cells
        left = active[_sl(m, slice(0, -1))]
        right = active[_sl(m, slice(1, None))]
        pl = p[_sl(m, slice(0, -1))]
        pr = p[_sl(m, slice(1, None))]
        ui = u[_sl(m, slice(1, -1))]
        sel = left & right
        masks = []
        for d in range(3):
            if d == m:
                msk = inset_mask(n_m, inset, faces=True)[1:-1]
            else:
                msk = inset_mask(p.shape[d], inset, faces=False)
            shape = [1, 1, 1]
            shape[d] = msk.size
            masks.append(msk.reshape(shape))
        sel = sel & masks[0] & masks[1] & masks[2]
        k = np.arange(1, n_m, dtype=float).reshape([-1 if d == m else 1 for d in range(3)])
        lower = np.broadcast_to(k < n_m / 2.0, sel.shape)  # mid-plane of the symmetric inset
        lo_sel, hi_sel = sel & lower, sel & ~lower
        if not lo_sel.any() or not hi_sel.any():
            raise UpscaleError(
                f"an inset half along axis {m} has no face between two fluid cells"
            )
        pf = 0.5 * (np.where(sel, pl, 0.0) + np.where(sel, pr, 0.0))
        p1 = float(pf[lo_sel].mean())
        p2 = float(pf[hi_sel].mean())
        v = float(ui[sel].mean())
        if not np.isfinite(v):
            raise UpscaleError("velocity has non-finite values on the inset faces")
        dx = 0.5 * (n_m - 2.0 * inset * n_m) * h[m]
        halves[m] = (p1, p2)
        dist[m] = dx
        grad[m] = -(p1 - p2) / dx
        vel[m] = phi * v
    return DarcyAverages(
        axis=int(axis),
        velocity=vel,
        pressure_gradient=grad,
        half_means=halves,
        centroid_distance=dist,
        fluid_fraction=phi,
    )


def hybge_inset_box(shape: Sequence[int], inset: float) -> tuple[slice, slice, slice]:
    """Cells whose centres lie inside the inset of a domain of ``shape`` (for metadata)."""
    out = []
    for n in shape:
        idx = np.flatnonzero(inset_mask(int(n), inset, faces=False))
        if idx.size == 0:
            raise UpscaleError(f"inset {inset} leaves no cell of {int(n)}")
        out.append(slice(int(idx[0]), int(idx[-1]) + 1))
    return tuple(out)  # type: ignore[return-value]


def upscale_hybge(solves: Iterable[SolveFields], inset: float = 0.09) -> Upscaled:
    """HybGe-Flow3D's upscaling of one to three solves (module doc).

    Parameters
    ----------
    solves : iterable of SolveFields
        Solves along distinct axes of the same sample; consumed once, in order.
    inset : float
        ``r`` (``upscale.inset``).

    Returns
    -------
    Upscaled
        ``inset_box`` is the cell box of the first solve's (padded) domain;
        ``averages[i].fluid_fraction`` is ``phi`` of solve ``i``.
    """
    return upscale_solves(
        solves,
        lambda s: hybge_inset_box(np.shape(s.fluid), inset),
        lambda s, box: hybge_averages(s.pressure, s.velocity, s.fluid, s.voxel_size,
                                      inset=inset, axis=s.axis),
    )


def upscale_with(formula: str, solves: Iterable[SolveFields], inset: float = 0.09) -> Upscaled:
    """Upscale with ``upscale.formula``: ``"eq19"`` (:func:`flowup.upscale.upscale`, the
    paper's printed eqs. 17-20) or ``"hybge-flow3d"`` (:func:`upscale_hybge`)."""
    from flowup.upscale.darcy import upscale

    if formula == "eq19":
        return upscale(solves, inset=inset)
    if formula == "hybge-flow3d":
        return upscale_hybge(solves, inset=inset)
    raise ValueError(f"upscale formula must be one of {FORMULAS}, got {formula!r}")
