# Conventions side by side (docs/upscale.md, "Conventions"): for the snapshots listed in a
# case's `comparison.snapshots`, K under each convention of `comparison.conventions` on
# the grid `comparison.grid_n`, in one table with the factor between them
# (results/{case}/comparison/table.csv + .h5, shown in the summary). The chain reuses the
# case's DEM snapshots (no DEM run) and the rules of the main chain, with the path prefix
# `chain` = "comparison/{conv}/n{grid}/" (common.smk); a rule-I grid or a K that the main
# or the Richardson chain already makes (same grid and conventions) is taken from there
# instead of being computed twice (flowup.config.solid_chain, conductivity_chain).


def comparison_cases():
    return [c for c in CASES if CASES[c]["comparison"]["snapshots"]]


def comparison_inputs(w):
    """K of each listed snapshot under each convention, from the chain that makes it."""
    cfg = CASES[w.case]
    grid = fcfg.comparison_grid_n(cfg)
    return [f"{RESULTS}/{w.case}/{fcfg.conductivity_chain(cfg, conv, grid, s)}upscale/K_{s}.h5"
            for s in cfg["comparison"]["snapshots"] for conv in cfg["comparison"]["conventions"]]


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
