# Conventions side by side (docs/upscale.md, "Conventions"): for the snapshots listed in a
# case's `comparison.snapshots`, K under each convention of `comparison.conventions` on
# the grid `comparison.grid_n`, in one table with the factor between them
# (results/{case}/comparison/table.csv + .h5, shown in the summary). The chain reuses the
# case's DEM snapshots (no DEM run) and the rules of the main chain, with the path prefix
# `chain` = "comparison/{conv}/n{grid}/" (common.smk); a rule-I grid or a K that the main
# or the Richardson chain already makes (same grid and conventions) is taken from there
# instead of being computed twice (chain_solid, comparison_K).


def comparison_cases():
    return [c for c in CASES if CASES[c]["comparison"]["snapshots"]]


def comparison_K(case, conv, grid, snap):
    own = CASES[case]["conventions"] == conv
    if own and int(grid) == CASES[case]["pore"]["grid_n"]:
        return f"{RESULTS}/{case}/upscale/K_{snap}.h5"
    if own and _richardson_has(case, grid, snap):
        return f"{RESULTS}/{case}/richardson/n{grid}/upscale/K_{snap}.h5"
    return f"{RESULTS}/{case}/comparison/{conv}/n{grid}/upscale/K_{snap}.h5"


def comparison_inputs(w):
    cfg = CASES[w.case]
    grid = fcfg.comparison_grid_n(cfg)
    return [comparison_K(w.case, conv, grid, snap)
            for snap in cfg["comparison"]["snapshots"]
            for conv in cfg["comparison"]["conventions"]]


rule comparison_table:
    input:
        comparison_inputs,
    output:
        h5=f"{RESULTS}/{{case}}/comparison/table.h5",
        csv=f"{RESULTS}/{{case}}/comparison/table.csv",
    params:
        comparison=lambda w: case_cfg(w.case, "comparison"),
        version=VERSION,
        stage="upscale",
    log:
        f"{LOGS}/comparison/{{case}}/table.log",
    script:
        "../scripts/upscale_comparison.py"
