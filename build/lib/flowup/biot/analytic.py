"""Series solution of 1D (Terzaghi) consolidation, for verifying the Biot solver.

Domain ``(0, L)``; a compressive load ``P`` [Pa] is applied at ``x = 0`` from ``t = 0+``,
which is also the drained face (``p(0) = 0``); ``u(L) = 0`` and no flux at ``x = L``;
``u = p = 0`` at ``t = 0``.  With ``E = lambda + 2 mu``, storage ``S = c0 + alpha^2 / E``,
consolidation coefficient ``c_v = K / S`` (``K = kappa / mu_f``) and undrained pressure
``p0 = alpha P / (E c0 + alpha^2)``:

    p(x, t) = sum_k 4 p0 / ((2k+1) pi) sin(w_k x) g_k(t),   w_k = (2k+1) pi / (2L)
    u(x, t) = (P (L - x) - alpha int_x^L p) / E
            = (P (L - x) - alpha sum_k a_k g_k(t) cos(w_k x) / w_k) / E

with ``g_k = exp(-c_v w_k^2 t)``.  Passing ``tau`` gives instead the solution that is exact
in space but backward-Euler in time, ``g_k = (1 + tau c_v w_k^2)^(-n)`` with ``n = t/tau``
(the discrete-in-time problem has the same eigenfunctions), which isolates the spatial
error of the discretization.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def terzaghi(
    x_cells: ArrayLike,
    x_nodes: ArrayLike,
    t: float,
    *,
    length: float,
    load: float,
    constrained_modulus: float,
    biot_alpha: float,
    c0: float,
    conductivity: float,
    tau: float | None = None,
    n_terms: int = 4000,
) -> tuple[np.ndarray, np.ndarray]:
    """Pressure at ``x_cells`` [Pa] and displacement at ``x_nodes`` [m] at time ``t`` [s].

    Parameters
    ----------
    x_cells, x_nodes : array_like
        Evaluation points for ``p`` and ``u`` [m].
    t : float
        Time [s], > 0.
    length : float
        Domain length [m].
    load : float
        Compressive load at ``x = 0`` [Pa].
    constrained_modulus : float
        ``lambda + 2 mu`` [Pa].
    biot_alpha : float
        Biot coefficient [1].
    c0 : float
        Specific storage [1/Pa].
    conductivity : float
        ``kappa / mu_f`` [m^2/(Pa s)].
    tau : float, optional
        If given, backward-Euler-in-time series (``t`` must be a multiple of ``tau``).
    n_terms : int
        Number of series terms.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``p`` at ``x_cells`` and ``u`` at ``x_nodes``.
    """
    if not t > 0:
        raise ValueError("t must be positive")
    E, a, L = constrained_modulus, biot_alpha, length
    S = c0 + a * a / E
    cv = conductivity / S
    p0 = a * load / (E * c0 + a * a)
    k = np.arange(n_terms)
    w = (2 * k + 1) * np.pi / (2 * L)
    if tau is None:
        g = np.exp(-cv * w**2 * t)
    else:
        n = int(round(t / tau))
        if abs(n * tau - t) > 1e-9 * tau:
            raise ValueError("t must be a multiple of tau for the backward-Euler series")
        g = np.exp(-n * np.log1p(tau * cv * w**2))
    coef = 4 * p0 / ((2 * k + 1) * np.pi) * g
    xc = np.asarray(x_cells, dtype=float)
    xn = np.asarray(x_nodes, dtype=float)
    p = np.sin(np.outer(xc, w)) @ coef
    integral = np.cos(np.outer(xn, w)) @ (coef / w)
    u = (load * (L - xn) - a * integral) / E
    return p, u
