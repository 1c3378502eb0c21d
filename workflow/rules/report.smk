# Report stage: figures (results/figures/...), results/summary.md(+html), snakemake --report.
# Numerics and drawing live in flowup.report; the scripts are thin adapters.
import json as _json
from pathlib import Path as _Path

from flowup.io import config_hash as _config_hash
from flowup.report import paper as _paper


report: "../report/workflow.rst"


FIGURES = f"{RESULTS}/figures"
CASE_FIGURES = ("load_porosity", "load_K", "porosity_K")
# name -> (studies compared at t = 3 s, title); only those whose studies all run.
_BIOT_COMPARISONS = {
    "alpha_comparison": (["ex61_ck0", "ex61_ck5", "ex61_ck7"],
                         "Example 6.2: Carman-Kozeny exponent alpha_CK = 0, 5, 7 (t = 3 s)"),
    "stiffness": (["ex61_ck7", "ex63_soft", "ex63_stiff"],
                  "Example 6.3: (lambda0, mu0), (lambda1, mu1), (lambda2, mu2), eta(0) = 0.35 "
                  "(t = 3 s)"),
    "stiffness_eta050": (["ex63_soft_eta050", "ex63_stiff_eta050"],
                         "Example 6.3: (lambda1, mu1), (lambda2, mu2), eta(0) = 0.50 (t = 3 s)"),
}
BIOT_COMPARISONS = {k: v for k, v in _BIOT_COMPARISONS.items()
                    if all(s in BIOT_EXAMPLES for s in v[0])}
REPORT_TIME = 3.0


# The paper's tables shipped with the package (flowup/data/paper, or $FLOWUP_PAPER_REFERENCE):
# declared inputs of every rule that draws or tabulates them, so editing one reruns those.
PAPER_DIR = str(_paper.find_reference_dir())
PAPER_TABLES = [str(_Path(PAPER_DIR) / _p.name) for _p in _paper.shipped_reference_files()]


def paper_reference_dir():
    return PAPER_DIR


def viscosity_of(case):
    return case_cfg(case, "flow")["viscosity"]


def parent_of(case):
    return case_cfg(case)["parent"]


def geometry_snaps(case):
    """Two geometries to show: first and peak load (derived: fewest/most spheres removed)."""
    ss = snapshots_of(case)
    if CASES[case]["kind"] == "derived":
        same = [s for s in ss if s.level == ss[0].level]
        return [ss[0].snap, same[-1].snap]
    peak = max((s for s in ss if s.branch == "L"), key=lambda s: s.load_kpa)
    return [ss[0].snap, peak.snap] if peak.snap != ss[0].snap else [ss[0].snap]


def geometry_labels(case):
    info = {s.snap: s for s in snapshots_of(case)}
    out = []
    for snap in geometry_snaps(case):
        s = info[snap]
        extra = f", removal set {s.removal_set}" if s.removal_set else ""
        out.append(f"{s.load_kpa:g} kPa ({s.branch}{extra})")
    return out


def biot_examples_on():
    return BIOT.get("examples", True)


def biot_cases_on():
    return BIOT.get("per_case", True)


def stokes_summaries():
    """(case, snap, axis) -> Stokes summary of every solve of the main chain: the solves
    whose convergence the summary lists."""
    return {(c, s, a): f"{RESULTS}/{c}/flow/stokes_{s}_{a}.h5"
            for c in CASES for s in snaps(c) for a in axes_of(c)}


def report_figure_targets():
    t = []
    for case in CASES:
        t += [f"{FIGURES}/{case}/{name}.png" for name in CASE_FIGURES]
        t += [f"{FIGURES}/{case}/ck_fit.png", f"{FIGURES}/{case}/assembly.png",
              f"{FIGURES}/{case}/flow_slices.png"]
    t += [f"{FIGURES}/{case}/removal.png" for case in DERIVED_CASES]
    if DEM_CASES:
        t.append(f"{FIGURES}/overview.png")
    if biot_examples_on():
        t += [f"{FIGURES}/biot/examples/{s}_profiles.png" for s in BIOT_EXAMPLES]
        t += [f"{FIGURES}/biot/{name}.png" for name in BIOT_COMPARISONS]
    if biot_cases_on():
        t += [f"{FIGURES}/biot/cases/{c}_profiles.png" for c in CASES]
        t.append(f"{FIGURES}/biot/cases_comparison.png")
    return t


def run_config():
    """The run's config without the sidecar switch: toggling `viewable` reruns nothing
    (docs/artifacts.md)."""
    return {k: v for k, v in config.items() if k != "viewable"}


def report_targets():
    return ([f"{RESULTS}/summary.md", f"{RESULTS}/summary.html", f"{RESULTS}/config.yaml"]
            + report_figure_targets())


def _none_constraint(names):
    return "|".join(re.escape(n) for n in names) or "(?!)"


rule report_case_figures:
    input:
        paper_tables=PAPER_TABLES,
        table=f"{RESULTS}/{{case}}/fit/table.csv",
    output:
        load_porosity=report(f"{FIGURES}/{{case}}/load_porosity.png",
                             caption="../report/load_porosity.rst", category="Upscaling",
                             subcategory="{case}", labels={"case": "{case}", "figure": "load - porosity"}),
        load_K=report(f"{FIGURES}/{{case}}/load_K.png", caption="../report/load_K.rst",
                      category="Upscaling", subcategory="{case}",
                      labels={"case": "{case}", "figure": "load - K"}),
        porosity_K=report(f"{FIGURES}/{{case}}/porosity_K.png",
                          caption="../report/porosity_K.rst", category="Upscaling",
                          subcategory="{case}", labels={"case": "{case}", "figure": "porosity - K"}),
        pdf=[f"{FIGURES}/{{case}}/{name}.pdf" for name in CASE_FIGURES],
    params:
        viscosity=lambda w: viscosity_of(w.case),
        paper=paper_reference_dir(),
        version=VERSION,
    log:
        f"{LOGS}/report/{{case}}/case_figures.log",
    script:
        "../scripts/report_case_figures.py"


rule report_overview:
    input:
        paper_tables=PAPER_TABLES,
        tables=expand(f"{RESULTS}/{{case}}/fit/table.csv", case=DEM_CASES),
    output:
        png=report(f"{FIGURES}/overview.png", caption="../report/overview.rst",
                   category="Upscaling", subcategory="All cases",
                   labels={"case": "all", "figure": "overview"}),
        pdf=f"{FIGURES}/overview.pdf",
    params:
        cases=DEM_CASES,
        viscosity={c: CASES[c]["flow"]["viscosity"] for c in DEM_CASES},
        paper=paper_reference_dir(),
        version=VERSION,
    log:
        f"{LOGS}/report/overview.log",
    script:
        "../scripts/report_overview.py"


rule report_removal:
    input:
        paper_tables=PAPER_TABLES,
        table=f"{RESULTS}/{{case}}/fit/table.csv",
        parent_table=lambda w: f"{RESULTS}/{parent_of(w.case)}/fit/table.csv",
    output:
        png=report(f"{FIGURES}/{{case}}/removal.png", caption="../report/removal.rst",
                   category="Upscaling", subcategory="{case}",
                   labels={"case": "{case}", "figure": "sphere removal"}),
        pdf=f"{FIGURES}/{{case}}/removal.pdf",
    wildcard_constraints:
        case=_none_constraint(DERIVED_CASES),
    params:
        parent=lambda w: parent_of(w.case),
        viscosity=lambda w: viscosity_of(w.case),
        paper=paper_reference_dir(),
        version=VERSION,
    log:
        f"{LOGS}/report/{{case}}/removal.log",
    script:
        "../scripts/report_removal.py"


rule report_ck:
    input:
        paper_tables=PAPER_TABLES,
        table=f"{RESULTS}/{{case}}/fit/table.csv",
        fit=f"{RESULTS}/{{case}}/fit/ck_fit.json",
        parent_table=lambda w: ([f"{RESULTS}/{parent_of(w.case)}/fit/table.csv"]
                                if parent_of(w.case) else []),
    output:
        png=report(f"{FIGURES}/{{case}}/ck_fit.png", caption="../report/ck_fit.rst",
                   category="Carman-Kozeny fits", subcategory="{case}",
                   labels={"case": "{case}", "figure": "Carman-Kozeny fit"}),
        pdf=f"{FIGURES}/{{case}}/ck_fit.pdf",
    params:
        viscosity=lambda w: viscosity_of(w.case),
        paper=paper_reference_dir(),
        version=VERSION,
    log:
        f"{LOGS}/report/{{case}}/ck_fit.log",
    script:
        "../scripts/report_ck.py"


rule report_geometry:
    input:
        snapshot=lambda w: dem_snapshot(w.case, geometry_snaps(w.case)[0]),
        stokes=lambda w: [f"{RESULTS}/{w.case}/flow/stokes_{s}_{axes_of(w.case)[0]}.h5"
                          for s in geometry_snaps(w.case)],
    output:
        assembly=report(f"{FIGURES}/{{case}}/assembly.png", caption="../report/assembly.rst",
                        category="DEM", subcategory="{case}",
                        labels={"case": "{case}", "figure": "sphere assembly"}),
        flow=report(f"{FIGURES}/{{case}}/flow_slices.png", caption="../report/flow_slices.rst",
                    category="Flow", subcategory="{case}",
                    labels={"case": "{case}", "figure": "velocity slices"}),
        pdf=[f"{FIGURES}/{{case}}/assembly.pdf", f"{FIGURES}/{{case}}/flow_slices.pdf"],
    params:
        labels=lambda w: geometry_labels(w.case),
        axis=lambda w: axes_of(w.case)[0],
        version=VERSION,
    log:
        f"{LOGS}/report/{{case}}/geometry.log",
    script:
        "../scripts/report_geometry.py"


rule report_biot_profiles:
    input:
        f"{RESULTS}/biot/{{group}}/{{study}}.h5",
    output:
        png=report(f"{FIGURES}/biot/{{group}}/{{study}}_profiles.png",
                   caption="../report/biot_profiles.rst", category="Biot",
                   subcategory="{group}", labels={"study": "{study}", "figure": "profiles"}),
        pdf=f"{FIGURES}/biot/{{group}}/{{study}}_profiles.pdf",
    wildcard_constraints:
        group="examples|cases",
        study=r"[A-Za-z0-9_.-]+",
    params:
        version=VERSION,
    log:
        f"{LOGS}/report/biot/{{group}}_{{study}}_profiles.log",
    script:
        "../scripts/report_biot_profiles.py"


def biot_compare_inputs(w):
    if w.name == "cases_comparison":
        return {c: f"{RESULTS}/biot/cases/{c}.h5" for c in CASES}
    return {s: f"{RESULTS}/biot/examples/{s}.h5" for s in BIOT_COMPARISONS[w.name][0]}


rule report_biot_compare:
    input:
        unpack(biot_compare_inputs),
    output:
        png=report(f"{FIGURES}/biot/{{name}}.png", caption="../report/biot_compare.rst",
                   category="Biot", subcategory="comparisons",
                   labels={"study": "{name}", "figure": "comparison at t = 3 s"}),
        pdf=f"{FIGURES}/biot/{{name}}.pdf",
    wildcard_constraints:
        name="|".join([*BIOT_COMPARISONS, "cases_comparison"]),
    params:
        title=lambda w: (BIOT_COMPARISONS[w.name][1] if w.name in BIOT_COMPARISONS else
                         "Example 6.1 with each case's Carman-Kozeny kappa(eta) (t = 3 s)"),
        time=REPORT_TIME,
        version=VERSION,
    log:
        f"{LOGS}/report/biot/{{name}}.log",
    script:
        "../scripts/report_biot_compare.py"


rule report_config:
    """results/config.yaml: the merged config of the run (every --configfile layer and
    --config key), which `flowup status` reads for its expected counts: first of all jobs,
    so that during a run with overlays or run_cases the status already counts against them."""
    output:
        f"{RESULTS}/config.yaml",
    priority: DEM_PRIORITY + 1
    params:
        # the text itself: a changed config rewrites the file (Snakemake's params trigger)
        text=fcfg.run_config_text(
            run_config(),
            f"The merged config of the last run of this results directory (flowup "
            f"{VERSION}, config hash {_config_hash(run_config())}).\n"
            "flowup status reads it; edit config/cases.yaml, not this file."),
    log:
        f"{LOGS}/report/config.log",
    script:
        "../scripts/report_config.py"


rule report_summary:
    input:
        paper_tables=PAPER_TABLES,
        tables=expand(f"{RESULTS}/{{case}}/fit/table.csv", case=list(CASES)),
        fits=expand(f"{RESULTS}/{{case}}/fit/ck_fit.json", case=list(CASES)),
        biot=lambda w: biot_targets(),
        richardson=lambda w: [f"{RESULTS}/{c}/richardson/estimate.csv" for c in richardson_cases()],
        comparison=lambda w: [f"{RESULTS}/{c}/comparison/table.csv" for c in comparison_cases()],
        stokes=lambda w: list(stokes_summaries().values()),
    output:
        md=f"{RESULTS}/summary.md",
        html=report(f"{RESULTS}/summary.html", caption="../report/summary.rst",
                    category="Summary", labels={"figure": "summary tables"}),
    params:
        cases=list(CASES),
        viscosity={c: CASES[c]["flow"]["viscosity"] for c in CASES},
        biot_examples=lambda w: ([f"{RESULTS}/biot/examples/{s}.json" for s in BIOT_EXAMPLES]
                                 if biot_examples_on() else []),
        biot_cases=lambda w: ([f"{RESULTS}/biot/cases/{c}.json" for c in CASES]
                              if biot_cases_on() else []),
        stokes_keys=lambda w: ["/".join(k) for k in stokes_summaries()],
        richardson_cases=lambda w: richardson_cases(),
        comparison_cases=lambda w: comparison_cases(),
        paper=paper_reference_dir(),
        config_hash=_config_hash(run_config()),
        profile=config.get("profile", ""),
        figures=lambda w: report_figure_targets(),
        version=VERSION,
        stage="report",
    log:
        f"{LOGS}/report/summary.log",
    script:
        "../scripts/report_summary.py"
