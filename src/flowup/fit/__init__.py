"""Fit stage: Carman-Kozeny fits and K(eta) look-up tables (paper §5.4.3, Table 2).

Public API
----------
fit_carman_kozeny(porosity, K, eta0=None, K0=None, confidence=0.95) -> CKFit
fit_power_law(porosity, K, eta_scale=1.0, anchor=None, confidence=0.95) -> PowerLawFit
fit_table(table, reference=None, eta0=None, confidence=0.95) -> CKFitSet
reference_state(table, load_kpa=100.0, branch="L") -> ReferenceState | None
PermeabilityTable (monotone PCHIP look-up), PermeabilityExtrapolationWarning
to_paper_units / from_paper_units (SI m^2/(Pa s) <-> paper cm^2/(Pa s) at L = 1 cm)

I/O lives in :mod:`flowup.fit.io` (``build_table``, ``write_table``, ``read_table``,
``write_fit``).  See ``docs/fit.md``.
"""

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job imports only what it uses
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.fit.carman_kozeny": [
        "COMPONENTS", "CKFit", "CKFitSet", "PowerLawFit", "ReferenceState",
        "fit_carman_kozeny", "fit_power_law", "fit_table", "mean_diagonal",
        "reference_state", "solved_components", "usable_rows",
    ],
    "flowup.fit.lookup": [
        "PermeabilityExtrapolationWarning", "PermeabilityTable", "isotonic_increasing",
    ],
    "flowup.fit.units": ["PAPER_UNITS", "SI_UNITS", "from_paper_units", "to_paper_units"],
})
