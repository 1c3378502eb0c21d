"""Report stage: figures, summary tables and the comparison with the paper.

Public API
----------
Inputs (:mod:`flowup.report.data`, through the producers' readers): ``read_case_table``,
``read_case_fit``, ``read_solves``, ``to_paper``; Biot results through
:func:`flowup.biot.io.read_result` and :func:`flowup.biot.io.read_metrics`.
Paper reference (:mod:`flowup.report.paper`): ``load_reference``, ``find_reference_dir``.
Figures (:mod:`flowup.report.figures`): ``plot_load_porosity``, ``plot_load_K``,
``plot_porosity_K``, ``plot_overview``, ``plot_removal``, ``plot_ck_fit``,
``plot_biot_profiles``, ``plot_biot_compare``, ``plot_flow_slices``, ``plot_assembly``.
Summary (:mod:`flowup.report.summary`): ``build_summary`` -> ``Document`` (Markdown/HTML).
File-level drivers for the workflow scripts (:mod:`flowup.report.build`): ``make_*``.
See ``docs/figures.md``.
"""

from flowup._lazy import attach

# imported on first use (flowup._lazy): a job imports only what it uses
__getattr__, __dir__, __all__ = attach(__name__, {
    "flowup.report.data": ["read_case_fit", "read_case_table", "read_solves", "to_paper"],
    "flowup.report.paper": ["find_reference_dir", "load_reference"],
})
