"""HybGe-Flow3D's geometry clean-up of a flow domain (``pore.cleanup: hybge-flow3d``).

The paper computes its Stokes solutions with HybGe-Flow3D, which cleans the voxel
geometry it is given before it meshes it (docs/upscale.md, "Conventions"); this is most
likely the paper's unexplained step ``omega^(r,t) -> omega^(r,tt)`` (§3). Two steps, both
on the whole domain HybGe-Flow3D receives (the trimmed sample *with* the inlet pad):

1. :func:`close_thin_channels` -- ``hgf::mesh::geo_sanity`` (numsol/HybGe-Flow3D,
   ``src/mesh/utilities.cpp``; ``FluidMesh::Sanity`` in costat/HybGe-Flow3D-1.0.0,
   ``src/hgfMeshCu.cu``, called when the fluid mesh is built). A fluid voxel becomes solid
   if, along *any* axis, both its neighbours are solid; a voxel on a domain face (index 0
   or ``n - 1`` along that axis) becomes solid if its one inward neighbour is solid. The
   sweep is repeated until nothing changes, so every channel one voxel wide closes, and
   closing propagates. The C++ sweeps in place (z, y, x order); the rule only ever adds
   solid and is monotone in the solid set, so the fixed point is the smallest solid set
   closed under the rule whatever the sweep order; the vectorised (Jacobi) iteration here
   reaches the same fixed point (tested against a literal transcription of the loop).
2. :func:`remove_dead_pores` -- ``hgf::mesh::remove_dead_pores`` (numsol only): every
   face-connected (6-neighbour) fluid component whose bounding box does not reach *all
   six* faces of the domain becomes solid.

Pure functions: arrays in, new arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.ndimage as ndi

from flowup.pore.geometry import AXIS_NAMES, FluidDomain, PoreGeometryError, porosity

#: values of ``pore.cleanup``
CLEANUP_MODES = ("none", "hybge-flow3d")


def _sl(ndim: int, axis: int, s: slice) -> tuple[slice, ...]:
    out = [slice(None)] * ndim
    out[axis] = s
    return tuple(out)


def thin_cells(solid: np.ndarray) -> np.ndarray:
    """Fluid cells that one sweep of ``geo_sanity`` turns solid (bool array).

    Parameters
    ----------
    solid : numpy.ndarray of bool, any ndim, every extent >= 2
        True = solid.
    """
    s = np.asarray(solid, dtype=bool)
    close = np.zeros_like(s)
    for d in range(s.ndim):
        # interior: solid on both sides along d
        close[_sl(s.ndim, d, slice(1, -1))] |= (
            s[_sl(s.ndim, d, slice(0, -2))] & s[_sl(s.ndim, d, slice(2, None))]
        )
        # domain faces: the one inward neighbour is solid
        close[_sl(s.ndim, d, slice(0, 1))] |= s[_sl(s.ndim, d, slice(1, 2))]
        close[_sl(s.ndim, d, slice(-1, None))] |= s[_sl(s.ndim, d, slice(-2, -1))]
    return close & ~s


def close_thin_channels(solid: np.ndarray, max_sweeps: int = 100_000) -> tuple[np.ndarray, int]:
    """``geo_sanity`` iterated to its fixed point.

    Parameters
    ----------
    solid : numpy.ndarray of bool, 3D (or any ndim), every extent >= 2
        True = solid; not modified.
    max_sweeps : int
        Safety bound (the iteration ends after at most one sweep per fluid cell).

    Returns
    -------
    solid : numpy.ndarray of bool
        A new array: the input solid plus the closed cells.
    sweeps : int
        Sweeps that changed something.
    """
    s = np.array(solid, dtype=bool)
    if any(n < 2 for n in s.shape):
        raise ValueError(f"every extent must be at least 2 cells, got shape {s.shape}")
    sweeps = 0
    while sweeps < max_sweeps:
        new = thin_cells(s)
        if not new.any():
            return s, sweeps
        s |= new
        sweeps += 1
    raise RuntimeError(f"geo_sanity did not reach a fixed point in {max_sweeps} sweeps")


def remove_dead_pores(fluid: np.ndarray) -> np.ndarray:
    """Keep the fluid components whose bounding box spans every face of the domain.

    Parameters
    ----------
    fluid : numpy.ndarray of bool, 3D
        True = fluid; not modified.

    Returns
    -------
    numpy.ndarray of bool
        The fluid cells kept (6-connectivity, as ``hgf::mesh::remove_dead_pores``).
    """
    f = np.asarray(fluid, dtype=bool)
    lab, n = ndi.label(f)
    keep = np.zeros(n + 1, dtype=bool)
    for k, box in enumerate(ndi.find_objects(lab), start=1):
        if box is None:
            continue
        keep[k] = all(sl.start == 0 and sl.stop == ext for sl, ext in zip(box, f.shape,
                                                                          strict=True))
    return keep[lab]


@dataclass(frozen=True)
class Cleanup:
    """Result of :func:`hybge_cleanup`.

    Attributes
    ----------
    fluid : numpy.ndarray of bool
        The cleaned domain.
    n_closed : int
        Fluid cells closed by :func:`close_thin_channels`.
    n_dead_pore : int
        Fluid cells of the components removed by :func:`remove_dead_pores`.
    sweeps : int
        Sweeps of ``geo_sanity`` that changed something.
    """

    fluid: np.ndarray
    n_closed: int
    n_dead_pore: int
    sweeps: int


def hybge_cleanup(fluid: np.ndarray) -> Cleanup:
    """HybGe-Flow3D's clean-up of a domain: :func:`close_thin_channels`, then
    :func:`remove_dead_pores` (the order of numsol/HybGe-Flow3D's drivers).

    Parameters
    ----------
    fluid : numpy.ndarray of bool, 3D
        The domain as HybGe-Flow3D would receive it (trimmed sample with the inlet pad).
    """
    f = np.asarray(fluid, dtype=bool)
    solid, sweeps = close_thin_channels(~f)
    closed = ~solid
    kept = remove_dead_pores(closed)
    return Cleanup(
        fluid=kept,
        n_closed=int(np.count_nonzero(f) - np.count_nonzero(closed)),
        n_dead_pore=int(np.count_nonzero(closed) - np.count_nonzero(kept)),
        sweeps=sweeps,
    )


def clean_domain(
    domain: FluidDomain,
    cleanup: str,
    label: str = "",
    voxels_per_diameter: float | None = None,
) -> FluidDomain:
    """Apply ``pore.cleanup`` to the flow domain of one axis.

    Parameters
    ----------
    domain : flowup.pore.FluidDomain
        Output of :func:`flowup.pore.pore_geometry` (trimmed, padded, connected).
    cleanup : {"none", "hybge-flow3d"}
        ``"none"`` returns ``domain`` unchanged; ``"hybge-flow3d"`` runs
        :func:`hybge_cleanup` on the padded domain. Every component that survives spans
        all six faces, hence contains the inlet pad: the result is the pad's component,
        which reaches the outlet.
    label : str
        Names the case, snapshot and axis in error messages.
    voxels_per_diameter : float, optional
        Mean sphere diameter over the voxel size, for the error message.

    Returns
    -------
    flowup.pore.FluidDomain
        A new domain; ``porosity`` gains ``cleanup_domain`` (fluid fraction of the whole
        cleaned padded domain: HybGe-Flow3D's ``porosity``) and ``connected`` /
        ``connected_sample`` describe the cleaned domain; ``cleanup``, ``n_cleanup_closed``
        and ``n_dead_pore`` record what was done.

    Raises
    ------
    flowup.pore.PoreGeometryError
        If no fluid path is left (the message suggests a finer grid).
    """
    if cleanup not in CLEANUP_MODES:
        raise ValueError(f"cleanup must be one of {CLEANUP_MODES}, got {cleanup!r}")
    if cleanup == "none":
        return domain
    res = hybge_cleanup(domain.fluid)
    sample = res.fluid[domain.sample_slices]
    if not res.fluid.any() or not sample.any():
        where = f"{label}: " if label else ""
        vpd = (f" at {voxels_per_diameter:.1f} voxels per mean sphere diameter"
               if voxels_per_diameter is not None and np.isfinite(voxels_per_diameter)
               else "")
        raise PoreGeometryError(
            f"{where}the HybGe-Flow3D clean-up (pore.cleanup: hybge-flow3d) leaves no fluid "
            f"path along axis {AXIS_NAMES[domain.axis]}{vpd}: it closed {res.n_closed} of "
            f"{int(domain.fluid.sum())} fluid cells (every channel one voxel wide) and "
            f"removed {res.n_dead_pore} in dead pores. Use a finer grid (pore.grid_n; "
            "about 9 voxels per diameter keep the pore space open) or pore.cleanup: none; "
            "no K is written"
        )
    steps = dict(domain.porosity)
    steps["cleanup_domain"] = porosity(res.fluid, fluid=True)
    steps["connected"] = steps["cleanup_domain"]
    steps["connected_sample"] = porosity(sample, fluid=True)
    return replace(domain, fluid=res.fluid, porosity=steps, cleanup=cleanup,
                   n_cleanup_closed=res.n_closed, n_dead_pore=res.n_dead_pore)
