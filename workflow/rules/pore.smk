# Pore stage (paper §3): rule-I voxelization, then per flow axis trim, pad on the inlet
# side and keep only fluid face-connected to the inlet (flowup.pore, docs/pore.md).


def pore_cells(w, grid_n=None):
    """Cells of the rule-I grid (N^3 bounds it: the longest box edge gets N cells)."""
    return int(case_cfg(w.case, "pore")["grid_n"] if grid_n is None else grid_n) ** 3


def voxelize_mem_mb(w, grid_n=None):
    # bool grid + int32 stamping temporaries, plus the interpreter
    return 400 + 6 * pore_cells(w, grid_n) // 10**6


def geometry_mem_mb(w, grid_n=None):
    # bool copies + int32 labels (ndimage.label) per cell, plus the interpreter
    return 400 + 16 * pore_cells(w, grid_n) // 10**6


rule pore_voxelize:
    input:
        lambda w: dem_snapshot(w.case, w.snap),
    output:
        f"{RESULTS}/{{case}}/pore/solid_{{snap}}.h5",
    params:
        pore=lambda w: case_cfg(w.case, "pore"),
        version=VERSION,
        stage="pore",
    resources:
        mem_mb=voxelize_mem_mb,
    log:
        f"{LOGS}/pore/{{case}}/solid_{{snap}}.log",
    script:
        "../scripts/pore_voxelize.py"


rule pore_geometry:
    # One job per snapshot writes the flow domain of each of the three axes (one artifact
    # per axis): the domains share the grid read, and 1000-job runs pay less per-job
    # start-up. All three are made even if a case solves fewer axes (cheap next to a solve).
    input:
        rules.pore_voxelize.output,
    output:
        **{a: f"{RESULTS}/{{case}}/pore/fluid_{{snap}}_{a}.h5" for a in AXES},
    params:
        pore=lambda w: case_cfg(w.case, "pore"),
        version=VERSION,
        stage="pore",
    resources:
        mem_mb=geometry_mem_mb,
    log:
        f"{LOGS}/pore/{{case}}/fluid_{{snap}}.log",
    script:
        "../scripts/pore_geometry.py"
