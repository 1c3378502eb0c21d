"""What the report shows, read through the readers of the stages that wrote it.

Each input is read by its producer's reader (:func:`flowup.fit.io.read_fit_table`,
:func:`flowup.fit.io.read_fit`, :func:`flowup.biot.io.read_result`,
:func:`flowup.biot.io.read_metrics`, :func:`flowup.flow.io.read_stokes_summary`), which
raises naming the file when it is missing or unreadable.  This module only adds what the
report itself needs: conductivities in the paper's units (``K11_paper``...,
Pa^-1 s^-1 cm^2, see :func:`to_paper`) and the fits with their prefactors in those units.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from flowup.fit.carman_kozeny import CKFit, PowerLawFit
from flowup.fit.io import FitArtifact, read_fit, read_fit_table
from flowup.fit.units import PAPER_BOX_LENGTH, SI_UNITS, to_paper_units
from flowup.io import ArtifactError

#: Diagonal conductivities of the fit table, m^2/(Pa s).
K_DIAG = ("K11", "K22", "K33")
#: Suffix of the paper-unit columns the report adds (``K11_paper``...).
PAPER_SUFFIX = "_paper"
#: Column with the mean of the diagonal in the paper's units.
KMEAN_PAPER = "Kmean_paper"


def to_paper(K_si: ArrayLike, viscosity: float = 1.0) -> np.ndarray:
    """SI conductivity (m^2/(Pa s)) -> the paper's Pa^-1 s^-1 cm^2 at mu = 1 Pa s.

    The physical conductivity of flowup's grains (the paper's 1 cm box holds grains of
    flowup's radii): :func:`flowup.fit.units.to_paper_units` with the paper's box edge,
    ``K_paper = 1e4 K_SI viscosity``, the conversion of the upscale stage's ``K_paper``.

    Parameters
    ----------
    K_si : array_like
        Conductivity, m^2/(Pa s), from solves with viscosity ``viscosity``.
    viscosity : float
        Viscosity of the Stokes solves, Pa s.

    Examples
    --------
    >>> float(to_paper(1e-10, 2.0))
    2e-06
    """
    return to_paper_units(K_si, PAPER_BOX_LENGTH, float(viscosity))


def paper_table(table: pd.DataFrame, viscosity: float = 1.0) -> pd.DataFrame:
    """The report's table: a fit table plus ``K11_paper``... and ``Kmean_paper``.

    Parameters
    ----------
    table : pandas.DataFrame
        A fit table as :func:`flowup.fit.io.read_fit_table` returns it (not modified).
    viscosity : float
        Viscosity of the case's solves, Pa s.
    """
    out = table.copy()
    out["load_kpa"] = out["load_kpa"].astype(float)
    for k in K_DIAG:
        out[f"{k}{PAPER_SUFFIX}"] = to_paper(out[k].to_numpy(dtype=float), viscosity)
    out[KMEAN_PAPER] = out[[f"{k}{PAPER_SUFFIX}" for k in K_DIAG]].mean(axis=1, skipna=False)
    return out


def read_case_table(path: str | os.PathLike, viscosity: float = 1.0) -> pd.DataFrame:
    """``results/{case}/fit/table.csv`` (:func:`flowup.fit.io.read_fit_table`) with the
    paper-unit columns of :func:`paper_table`."""
    return paper_table(read_fit_table(path), viscosity)


def _scaled(fit: PowerLawFit, factor: float) -> PowerLawFit:
    lo, hi = fit.prefactor_ci
    return dataclasses.replace(fit, prefactor=fit.prefactor * factor,
                               prefactor_ci=(lo * factor, hi * factor))


def paper_fit(art: FitArtifact, viscosity: float = 1.0) -> CKFit:
    """The mean-diagonal fit of ``ck_fit.json`` with prefactors (and ``K0``) in the paper's
    units; exponents, standard errors and the band of the mean are unchanged by the
    conversion (a constant factor on K shifts ``ln K`` only).

    Raises
    ------
    flowup.io.ArtifactError
        If the fit is not in SI units (naming the file).
    """
    if art.units != SI_UNITS:
        raise ArtifactError(f"{art.path}: fit in {art.units!r}, expected {SI_UNITS!r}")
    f = float(to_paper(1.0, viscosity))
    m = art.mean
    return CKFit(raw=_scaled(m.raw, f),
                 normalized=None if m.normalized is None else _scaled(m.normalized, f),
                 eta0=m.eta0, K0=None if m.K0 is None else m.K0 * f)


def read_case_fit(path: str | os.PathLike, viscosity: float = 1.0) -> CKFit:
    """``results/{case}/fit/ck_fit.json`` (:func:`flowup.fit.io.read_fit`) as
    :func:`paper_fit`."""
    return paper_fit(read_fit(path), viscosity)


def read_solves(paths: Mapping[tuple[str, str, str], str | os.PathLike]) -> pd.DataFrame:
    """One row per Stokes summary: ``case, snap, axis, converged, residual, iterations``.

    Parameters
    ----------
    paths : mapping
        ``(case, snap, axis)`` -> ``results/{case}/flow/stokes_{snap}_{axis}.h5`` (the
        declared inputs of the summary rule), read by
        :func:`flowup.flow.io.read_stokes_summary`.
    """
    from flowup.flow.io import read_stokes_summary

    rows = []
    for (case, snap, axis), path in paths.items():
        s = read_stokes_summary(path)
        rows.append({"case": case, "snap": snap, "axis": axis, "converged": s.converged,
                     "residual": s.residual, "iterations": s.iterations})
    cols = ["case", "snap", "axis", "converged", "residual", "iterations"]
    return pd.DataFrame(rows, columns=cols)
