"""Flow domain of one direction: trim, pad on the inlet side, connectivity (paper §3.2-3.3).

Starting from the rule-I ``solid`` grid (:mod:`flowup.pore.voxelize`), for a flow ``axis``:

1. **trim** (eqs. 9-10): ``t = round(p1 N)`` cells are cut from *every* face (all three
   axes, whatever the flow direction), so the three flow solves share one *sample* box;
2. **pad** (eqs. 11-12): ``q = round(p2 N)`` layers of fluid are added before the inlet
   face along ``axis`` (over the trimmed cross-section); the inlet is face 0 of the padded
   domain, the outlet its last face along ``axis``;
3. **connectivity** (eq. 15): fluid cells not face-connected (6-connectivity) to the
   inlet are turned solid. Optionally (``dead_ends="remove"``) the *dead ends* are removed
   too, see below.

``N`` is the reference number of cells per side (``pore.grid_n``, the longest edge of the
grid); ``round`` rounds halves up (``p1 N`` = 0.96 -> 1 cell at N = 48, 4 cells at N = 200;
``p2 N`` = 2.4 -> 2, 10). The paper requires ``p1 N`` and ``p2 N`` to be integers; rounding
is the closest admissible choice for any ``N``.

Dead ends
---------
Because the pad is all fluid, every fluid component of the trimmed sample that touches
the sample's inlet face is connected to the inlet. A component that touches the inlet face
but not the outlet face is a pocket opening only onto the pad: by mass conservation its
net flux is exactly zero (it can hold only weak recirculation). ``dead_ends="keep"``
(default) leaves such pockets in the domain, where the Stokes solve treats them exactly;
``"remove"`` keeps only the fluid components of the sample that touch both the inlet and
the outlet face. Cul-de-sacs branching off a percolating component are part of that
component and are never removed (finding them needs a biconnectivity analysis; they carry
zero net flux as well and Stokes handles them exactly).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flowup.pore.voxelize import round_half_up

AXIS_NAMES = ("x", "y", "z")
DEAD_END_MODES = ("keep", "remove")
#: keys of :attr:`FluidDomain.porosity`, in pipeline order
POROSITY_STEPS = ("rule_I", "trimmed", "padded", "connected", "connected_sample")


class PoreGeometryError(ValueError):
    """The pore space admits no flow domain (no fluid, no path inlet -> outlet, ...)."""


def axis_index(axis: int | str) -> int:
    """``0, 1, 2`` from ``0, 1, 2`` or ``"x", "y", "z"``."""
    if isinstance(axis, str):
        if axis.lower() not in AXIS_NAMES:
            raise ValueError(f"axis must be one of {AXIS_NAMES}, got {axis!r}")
        return AXIS_NAMES.index(axis.lower())
    if int(axis) not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
    return int(axis)


def layer_cells(fraction: float, grid_n: int) -> int:
    """Whole cells for a fraction of ``N`` (``round(fraction * N)``, halves up)."""
    if fraction < 0:
        raise ValueError(f"fraction must be non-negative, got {fraction}")
    return round_half_up(fraction * grid_n)


def porosity(solid_or_fluid: np.ndarray, fluid: bool = False) -> float:
    """Fluid fraction of a grid (``fluid=True`` when the array marks fluid)."""
    arr = np.asarray(solid_or_fluid, dtype=bool)
    if arr.size == 0:
        return float("nan")
    f = float(np.count_nonzero(arr)) / arr.size
    return f if fluid else 1.0 - f


def trim(solid: np.ndarray, cells: int) -> np.ndarray:
    """Cut ``cells`` layers from every face (eqs. 9-10); returns a new array."""
    arr = np.asarray(solid, dtype=bool)
    if cells < 0:
        raise ValueError(f"trim cells must be non-negative, got {cells}")
    if any(2 * cells >= n for n in arr.shape):
        raise PoreGeometryError(
            f"trimming {cells} cells per face leaves nothing of a {arr.shape} grid"
        )
    if cells == 0:
        return arr.copy()
    return arr[cells:-cells, cells:-cells, cells:-cells].copy()


def pad_inlet(fluid: np.ndarray, axis: int, cells: int) -> np.ndarray:
    """Add ``cells`` fluid layers before index 0 along ``axis`` (eqs. 11-12)."""
    arr = np.asarray(fluid, dtype=bool)
    if cells < 0:
        raise ValueError(f"pad cells must be non-negative, got {cells}")
    shape = list(arr.shape)
    shape[axis] = cells
    return np.concatenate([np.ones(shape, dtype=bool), arr], axis=axis)


def _face_labels(lab: np.ndarray, axis: int, index: int) -> np.ndarray:
    vals = np.unique(np.take(lab, index, axis=axis))
    return vals[vals > 0]


@dataclass(frozen=True)
class Connectivity:
    """Result of :func:`connect_sample`.

    Attributes
    ----------
    fluid : numpy.ndarray of bool
        Fluid cells of the sample that are kept.
    n_isolated : int
        Fluid cells not connected to the inlet face (removed, eq. 15).
    n_dead_end : int
        Fluid cells connected to the inlet face whose component misses the outlet face
        (kept or removed according to ``dead_ends``).
    n_percolating : int
        Fluid cells of components touching both inlet and outlet faces.
    """

    fluid: np.ndarray
    n_isolated: int
    n_dead_end: int
    n_percolating: int


def connect_sample(
    fluid: np.ndarray, axis: int, dead_ends: str = "keep", label: str = ""
) -> Connectivity:
    """Keep fluid face-connected to the inlet face of the (trimmed, unpadded) sample.

    Parameters
    ----------
    fluid : numpy.ndarray of bool
        Fluid cells of the trimmed sample.
    axis : int
        Flow axis; the inlet face is index 0, the outlet the last index along it.
    dead_ends : {"keep", "remove"}
        Treatment of inlet-connected components that miss the outlet (module docstring).
    label : str
        Names the geometry in error messages (e.g. ``"results/A/pore/solid_01.h5, axis x"``).

    Raises
    ------
    PoreGeometryError
        If no fluid component connects the inlet face to the outlet face.
    """
    if dead_ends not in DEAD_END_MODES:
        raise ValueError(f"dead_ends must be one of {DEAD_END_MODES}, got {dead_ends!r}")
    arr = np.asarray(fluid, dtype=bool)
    where = f"{label}: " if label else ""
    if not arr.any():
        raise PoreGeometryError(f"{where}the sample has no fluid cell (all solid)")
    import scipy.ndimage as ndi  # here, not at the top: readers of pore artifacts skip it

    # default structure of ndi.label in 3D is the 6-neighbourhood (shared faces)
    lab, n = ndi.label(arr)
    inlet = _face_labels(lab, axis, 0)
    outlet = _face_labels(lab, axis, -1)
    through = np.intersect1d(inlet, outlet)
    if through.size == 0:
        raise PoreGeometryError(
            f"{where}no fluid path connects the inlet to the outlet along axis "
            f"{AXIS_NAMES[axis]} ({n} fluid components, {inlet.size} touch the inlet, "
            f"{outlet.size} the outlet); the Stokes problem has no flow"
        )
    sizes = np.bincount(lab.ravel(), minlength=n + 1)
    sizes[0] = 0
    in_inlet = np.zeros(n + 1, dtype=bool)
    in_inlet[inlet] = True
    in_through = np.zeros(n + 1, dtype=bool)
    in_through[through] = True
    keep = in_through if dead_ends == "remove" else in_inlet
    return Connectivity(
        fluid=keep[lab],
        n_isolated=int(sizes[~in_inlet].sum()),
        n_dead_end=int(sizes[in_inlet & ~in_through].sum()),
        n_percolating=int(sizes[in_through].sum()),
    )


@dataclass(frozen=True)
class FluidDomain:
    """The flow domain of one direction (trimmed sample plus inlet pad).

    Attributes
    ----------
    fluid : numpy.ndarray of bool
        Domain cells, shape ``sample_shape`` with ``pad_cells`` added along ``axis``.
    axis : int
        Flow axis (inlet at index 0, outlet at the last index).
    trim_cells, pad_cells : int
        Layers trimmed per face, fluid layers padded before the inlet.
    sample_shape : tuple of int
        Shape of the trimmed sample (same for every axis).
    porosity : dict
        Fluid fraction after each step (:data:`POROSITY_STEPS`): ``rule_I`` (whole rule-I
        grid), ``trimmed`` (trimmed sample), ``padded`` (padded domain, before the
        connectivity step), ``connected`` (final padded domain), ``connected_sample``
        (final domain without the pad: the effective porosity of the sample).
    n_isolated, n_dead_end : int
        Sample fluid cells not connected to the inlet (removed); inlet-connected cells of
        components missing the outlet (removed only with ``dead_ends="remove"``).
    dead_ends : str
        ``"keep"``, ``"remove"``, or ``"unchecked"`` when the connectivity step was skipped.
    cleanup : str
        ``pore.cleanup`` applied afterwards (:func:`flowup.pore.cleanup.clean_domain`).
    n_cleanup_closed, n_dead_pore : int
        Fluid cells the clean-up closed (thin channels) and removed (dead pores).
    """

    fluid: np.ndarray
    axis: int
    trim_cells: int
    pad_cells: int
    sample_shape: tuple[int, int, int]
    porosity: dict[str, float] = field(default_factory=dict)
    n_isolated: int = 0
    n_dead_end: int = 0
    dead_ends: str = "keep"
    cleanup: str = "none"
    n_cleanup_closed: int = 0
    n_dead_pore: int = 0

    @property
    def sample_slices(self) -> tuple[slice, slice, slice]:
        """Index of the sample inside the domain (the pad excluded)."""
        sl = [slice(None)] * 3
        sl[self.axis] = slice(self.pad_cells, None)
        return tuple(sl)  # type: ignore[return-value]


def pore_geometry(
    solid: np.ndarray,
    axis: int | str,
    trim_fraction: float = 0.02,
    pad_fraction: float = 0.05,
    dead_ends: str = "keep",
    grid_n: int | None = None,
    connectivity: bool = True,
    label: str = "",
) -> FluidDomain:
    """Trim, pad and connect the rule-I grid for one flow direction (paper §3.2-3.3).

    Parameters
    ----------
    solid : numpy.ndarray of bool
        Rule-I grid (True = solid), any 3D shape.
    axis : int or str
        Flow axis (0/1/2 or "x"/"y"/"z").
    trim_fraction : float
        ``p1``: fraction of ``grid_n`` trimmed from every face (``pore.trim``).
    pad_fraction : float
        ``p2``: fluid layers before the inlet as a fraction of ``grid_n`` (``pore.pad``).
    dead_ends : {"keep", "remove"}
        Treatment of pockets connected to the inlet only (module docstring).
    grid_n : int, optional
        Reference ``N`` for the rounding (default: the longest edge of ``solid``).
    connectivity : bool
        Apply eq. 15 (default). When False, the padded domain is returned as is.
    label : str
        Names the geometry in error messages.

    Raises
    ------
    PoreGeometryError
        If the sample is all solid or no fluid path reaches the outlet.
    """
    a = axis_index(axis)
    arr = np.asarray(solid, dtype=bool)
    if arr.ndim != 3:
        raise ValueError(f"solid must be a 3D array, got shape {arr.shape}")
    n_ref = int(grid_n) if grid_n is not None else max(arr.shape)
    where = f"{label}: " if label else ""
    t = layer_cells(trim_fraction, n_ref)
    q = layer_cells(pad_fraction, n_ref)
    try:
        sample_solid = trim(arr, t)
    except PoreGeometryError as exc:
        raise PoreGeometryError(f"{where}{exc}") from None
    sample = ~sample_solid
    steps = {"rule_I": porosity(arr), "trimmed": porosity(sample, fluid=True)}
    padded = pad_inlet(sample, a, q)
    steps["padded"] = porosity(padded, fluid=True)
    n_isolated = n_dead_end = 0
    mode = dead_ends
    if connectivity:
        conn = connect_sample(sample, a, dead_ends=dead_ends, label=label)
        sample = conn.fluid
        n_isolated, n_dead_end = conn.n_isolated, conn.n_dead_end
        padded = pad_inlet(sample, a, q)
    else:
        mode = "unchecked"
        if not sample.any():
            raise PoreGeometryError(f"{where}the sample has no fluid cell (all solid)")
    steps["connected"] = porosity(padded, fluid=True)
    steps["connected_sample"] = porosity(sample, fluid=True)
    return FluidDomain(
        fluid=padded,
        axis=a,
        trim_cells=t,
        pad_cells=q,
        sample_shape=tuple(int(s) for s in sample.shape),  # type: ignore[arg-type]
        porosity=steps,
        n_isolated=n_isolated,
        n_dead_end=n_dead_end,
        dead_ends=mode,
    )
