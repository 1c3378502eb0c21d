"""The paper's tables as reference data for figures and the summary (never as results).

The CSVs ship with the package in ``flowup/data/paper`` (``paper_upscaling.csv``,
``paper_upscaling_removed.csv``, ``paper_ck_fits.csv``, ``paper_biot_table3.csv``,
``paper_biot_table4.csv``; figures transcribed from the paper's Tables 2-10). They list
conductivities as ``K x 1e7`` and ``C1 x 1e3``, ``C2 x 1e7`` in Pa^-1 s^-1 cm^2 (the paper's
scaling, L = 1 cm, mu = 1 Pa s); this module returns plain values in those units (the
factors applied) under flowup's column names.

A directory given explicitly (or through ``$FLOWUP_PAPER_REFERENCE``) that lacks a table
gives empty frames and a note; the shipped tables are always there.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from flowup.data import paper_dir

#: Environment variable that overrides the reference directory.
REFERENCE_ENV = "FLOWUP_PAPER_REFERENCE"
#: Units of every conductivity returned here (the paper's tables).
PAPER_K_UNITS = "Pa^-1 s^-1 cm^2"

UPSCALING_CSV = "paper_upscaling.csv"
REMOVED_CSV = "paper_upscaling_removed.csv"
CK_CSV = "paper_ck_fits.csv"
BIOT3_CSV = "paper_biot_table3.csv"
BIOT4_CSV = "paper_biot_table4.csv"

#: lambda and mu of Example 6.1 (Table 1; Table 4 row 0), Pa.
LAMBDA0, MU0 = 2.8846e7, 1.9231e7
#: Things in the paper's tables a reader of a comparison should know (see docs/figures.md).
PAPER_NOTES = (
    "Table 2's normalized fit is anchored: C2 equals the measured mean K at 100 kPa (L) and "
    "alpha2 is a one-parameter log-log fit through that point (reproduced to 0.03); an "
    "unconstrained fit would give alpha2 = alpha1.",
    "Table 2's (D.r) fit uses the 12 D.r geometries plus the three (D) snapshots they were "
    "made from (100, 500, 1000 kPa, L): alpha1 = 6.06, C1 = 0.285e-3 are reproduced only "
    "with those 15 points.",
    "Tables 7 and 8 lack one row each (B2 800 kPa L, C 200 kPa U): the paper's Stokes solves "
    "did not converge there.",
    "Table 4: the rows for (lambda1, mu1) and (lambda2, mu2) have porosities near 0.5 although "
    "Example 6.1 starts from eta = 0.35 (the alpha = 7 row of Table 3 gives 0.345-0.351); "
    "those two rows appear to come from runs with another initial porosity.",
    "Example 6.1 prints lambda = 2.8446e7 Pa, Table 1 and Table 4 give 2.8846e7 Pa.",
)


@dataclass(frozen=True)
class PaperReference:
    """The paper's tables (empty frames when unavailable).

    Attributes
    ----------
    directory : Path or None
        Where the CSVs were read from.
    upscaling : pandas.DataFrame
        Columns ``case, load_kpa, branch, removal_set, porosity, K11, K22, K33`` (K in
        Pa^-1 s^-1 cm^2); Tables 5-10, removal sets of (D.r) with ``branch = "L"``.
    ck : pandas.DataFrame
        Table 2, index ``case``; columns ``C1, alpha1, C2, alpha2, eta0`` (C in
        Pa^-1 s^-1 cm^2).
    biot3 : pandas.DataFrame
        Table 3: ``alpha_CK, u_inf_mm, p_inf_kpa, eta_min, eta_max, T_eq``.
    biot4 : pandas.DataFrame
        Table 4: ``lambda_Pa, mu_Pa, u_inf_mm, p_inf_kpa, eta_min, eta_max``.
    notes : tuple of str
        Why something is missing.
    """

    directory: Path | None
    upscaling: pd.DataFrame = field(default_factory=pd.DataFrame)
    ck: pd.DataFrame = field(default_factory=pd.DataFrame)
    biot3: pd.DataFrame = field(default_factory=pd.DataFrame)
    biot4: pd.DataFrame = field(default_factory=pd.DataFrame)
    notes: tuple[str, ...] = ()

    @property
    def available(self) -> bool:
        return not self.upscaling.empty

    def case_table(self, case: str) -> pd.DataFrame:
        """Rows of one case (empty frame when the paper has no such case)."""
        if self.upscaling.empty:
            return self.upscaling
        return self.upscaling[self.upscaling["case"] == case].reset_index(drop=True)

    def has_case(self, case: str) -> bool:
        return not self.case_table(case).empty


def shipped_reference_dir() -> Path:
    """Directory of the paper's tables shipped as package data (``flowup/data/paper``)."""
    return paper_dir()


def shipped_reference_files() -> list[Path]:
    """The shipped CSVs, e.g. to declare them as inputs of the report rules."""
    d = shipped_reference_dir()
    return [d / name for name in (UPSCALING_CSV, REMOVED_CSV, CK_CSV, BIOT3_CSV, BIOT4_CSV)]


def find_reference_dir() -> Path:
    """The directory of the paper's CSVs: ``$FLOWUP_PAPER_REFERENCE`` when set, otherwise
    the tables shipped with the package."""
    env = os.environ.get(REFERENCE_ENV)
    return Path(env).resolve() if env else shipped_reference_dir()


def _scaled(df: pd.DataFrame, suffix: str, factor: float) -> pd.DataFrame:
    out = df.copy()
    for col in list(out.columns):
        if col.endswith(suffix):
            out[col[: -len(suffix)]] = pd.to_numeric(out[col], errors="coerce") * factor
            out = out.drop(columns=col)
    return out


def _read_upscaling(directory: Path) -> pd.DataFrame:
    main = pd.read_csv(directory / UPSCALING_CSV)
    main = _scaled(main, "_e7", 1e-7).rename(columns={"load_kPa": "load_kpa", "phase": "branch"})
    main["removal_set"] = 0
    frames = [main]
    removed_path = directory / REMOVED_CSV
    if removed_path.is_file():
        rem = pd.read_csv(removed_path)
        rem = _scaled(rem, "_e7", 1e-7).rename(columns={"load_kPa": "load_kpa"})
        rem["branch"] = "L"
        frames.append(rem)
    out = pd.concat(frames, ignore_index=True)
    out["case"] = out["case"].astype(str)
    out["branch"] = out["branch"].astype(str)
    out["load_kpa"] = out["load_kpa"].astype(float)
    out["removal_set"] = out["removal_set"].astype(int)
    cols = ["case", "load_kpa", "branch", "removal_set", "porosity", "K11", "K22", "K33"]
    return out[cols]


def _read_ck(directory: Path) -> pd.DataFrame:
    ck = pd.read_csv(directory / CK_CSV)
    ck = _scaled(_scaled(ck, "_e3", 1e-3), "_e7", 1e-7)
    ck["case"] = ck["case"].astype(str)
    return ck.set_index("case")[["C1", "alpha1", "C2", "alpha2", "eta0"]]


def _read_biot3(directory: Path) -> pd.DataFrame:
    t3 = pd.read_csv(directory / BIOT3_CSV)
    return t3.rename(
        columns={
            "u_inf_at_t3": "u_inf_mm",
            "p_inf_at_t3": "p_inf_kpa",
            "eta_min_at_t3": "eta_min",
            "eta_max_at_t3": "eta_max",
        }
    ).astype(float)


def _read_biot4(directory: Path) -> pd.DataFrame:
    t4 = pd.read_csv(directory / BIOT4_CSV)
    t4 = _scaled(t4, "_e7_Pa", 1e7).rename(
        columns={"lambda": "lambda_Pa", "mu": "mu_Pa", "u_mm": "u_inf_mm", "p_kPa": "p_inf_kpa"}
    )
    return t4.astype(float)


def load_reference(directory: str | os.PathLike | None = None) -> PaperReference:
    """Read the paper's tables from ``directory`` (default: :func:`find_reference_dir`).

    Never raises for missing or unreadable files; the ``notes`` say what is absent.
    """
    d = Path(directory) if directory is not None else find_reference_dir()
    if not d.is_dir():
        return PaperReference(None, notes=(f"paper reference tables not found at {d}",))
    notes: list[str] = []
    parts: dict[str, pd.DataFrame] = {}
    for key, fname, reader in (
        ("upscaling", UPSCALING_CSV, _read_upscaling),
        ("ck", CK_CSV, _read_ck),
        ("biot3", BIOT3_CSV, _read_biot3),
        ("biot4", BIOT4_CSV, _read_biot4),
    ):
        try:
            parts[key] = reader(d)
        except (OSError, KeyError, ValueError, pd.errors.ParserError) as exc:
            notes.append(f"{d / fname}: not usable ({exc})")
            parts[key] = pd.DataFrame()
    return PaperReference(d, notes=tuple(notes), **parts)
