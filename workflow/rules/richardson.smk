# Discretization error of K (issue: two resolutions + Richardson; docs/upscale.md).
# For the snapshots listed in a case's `richardson.snapshots`, the pore -> flow -> upscale
# chain runs once more on the fine grid round(grid_n * ratio) under
# results/{case}/richardson/n{grid}/ (the rules of the main chain with the path prefix
# `chain` = "richardson/n{grid}/", common.smk: only grid_n differs), and one job per case
# combines coarse and fine K into the Richardson estimate (flowup.upscale.richardson):
# results/{case}/richardson/estimate.h5 and estimate.csv.


def fine_grid(case):
    return fcfg.richardson_grid_n(CASES[case])


def richardson_cases():
    return [c for c in CASES if CASES[c]["richardson"]["snapshots"]]


rule richardson_estimate:
    input:
        coarse=lambda w: [f"{RESULTS}/{w.case}/upscale/K_{s}.h5"
                          for s in case_cfg(w.case, "richardson")["snapshots"]],
        fine=lambda w: [f"{RESULTS}/{w.case}/richardson/n{fine_grid(w.case)}/upscale/K_{s}.h5"
                        for s in case_cfg(w.case, "richardson")["snapshots"]],
    output:
        h5=f"{RESULTS}/{{case}}/richardson/estimate.h5",
        csv=f"{RESULTS}/{{case}}/richardson/estimate.csv",
    params:
        richardson=lambda w: case_cfg(w.case, "richardson"),
        version=VERSION,
        stage="upscale",
    log:
        f"{LOGS}/richardson/{{case}}/estimate.log",
    script:
        "../scripts/upscale_richardson.py"
