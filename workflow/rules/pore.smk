# Pore stage (paper §3): rule-I voxelization, then per flow axis trim, pad on the inlet
# side and keep only fluid face-connected to the inlet (flowup.pore, docs/pore.md).


def pore_cells(w):
    """Cells of the rule-I grid (N^3 bounds it: the longest box edge gets N cells)."""
    return int(chain_cfg(w)["pore"]["grid_n"]) ** 3


def voxelize_mem_mb(w):
    # bool grid + int32 stamping temporaries
    return PYTHON_JOB_MB + 6 * pore_cells(w) // 10**6


def geometry_mem_mb(w):
    # bool copies + int32 labels (ndimage.label) per cell
    return PYTHON_JOB_MB + 16 * pore_cells(w) // 10**6


# Both rules serve every chain (common.smk, `chain`): the main one, the Richardson grid
# and the conventions comparison.
rule pore_voxelize:
    input:
        lambda w: dem_snapshot(w.case, w.snap),
    output:
        f"{RESULTS}/{{case}}/{{chain}}pore/solid_{{snap}}.h5",
    wildcard_constraints:
        chain=SOLID_CHAINS,
    params:
        pore=lambda w: chain_cfg(w)["pore"],
        version=VERSION,
        stage="pore",
    resources:
        mem_mb=voxelize_mem_mb,
    priority: PORE_PRIORITY
    log:
        f"{LOGS}/pore/{{case}}/{{chain}}solid_{{snap}}.log",
    script:
        "../scripts/pore_voxelize.py"


rule pore_geometry:
    # One job per snapshot writes the flow domain of each of the three axes (one artifact
    # per axis): the domains share the grid read, and 1000-job runs pay less per-job
    # start-up. All three are made even if a case solves fewer axes (cheap next to a solve).
    input:
        chain_solid,
    output:
        **{a: f"{RESULTS}/{{case}}/{{chain}}pore/fluid_{{snap}}_{a}.h5" for a in AXES},
    wildcard_constraints:
        chain=CHAINS,
    params:
        pore=lambda w: chain_cfg(w)["pore"],
        version=VERSION,
        stage="pore",
    resources:
        mem_mb=geometry_mem_mb,
    priority: PORE_PRIORITY
    log:
        f"{LOGS}/pore/{{case}}/{{chain}}fluid_{{snap}}.log",
    script:
        "../scripts/pore_geometry.py"
