# DEM stage (paper §2): packing generation, LIGGGHTS preparation (relax + hydrostatic),
# one cached target per load level (restart + snapshot + log), nested removal (derived cases).
# Numerics live in flowup.dem; the scripts are thin adapters. See docs/dem.md.

# keys of the dem section that shape the generated packing (the packing rule gets only these)
PACKING_KEYS = ("box_length", "rmin", "rmax", "radius_scale", "initial_porosity", "seed",
                "density")


def dem_protocol(case):
    """The dem section a LIGGGHTS job depends on: without the load list (a level gets its own
    load through `snapshot`, so editing the list reruns only the levels whose load or
    history changed) and without `ranks` (parallelism does not change the physics)."""
    dem = case_cfg(case, "dem")
    return {k: v for k, v in dem.items() if k not in ("loads_kpa", "ranks")}


# The job's own Python on top of LIGGGHTS: on a cluster, Snakemake inside the job (~190 MB)
# and the rule's script (~170 MB) run beside the ranks; measured 456 MB for the two in the
# batch step of a 2-rank SLURM job (docs/cluster.md, "Measured run").
DEM_JOB_PYTHON_MB = 500


def dem_mem_mb(case, ranks):
    """Memory reservation of a DEM job, MB: LIGGGHTS and its launcher (estimate per rank,
    from the sphere count) plus the job's Python processes."""
    from flowup.dem.packing import estimate_memory_mb

    return estimate_memory_mb(case_cfg(case, "dem"), ranks) + DEM_JOB_PYTHON_MB


rule dem_packing:
    output:
        data=f"{RESULTS}/{{case}}/dem/packing.data",
    params:
        dem=lambda w: {k: case_cfg(w.case, "dem")[k] for k in PACKING_KEYS},
        version=VERSION,
        stage="dem",
    priority: DEM_PRIORITY
    log:
        f"{LOGS}/dem/{{case}}/packing.log",
    script:
        "../scripts/dem_packing.py"


rule dem_prepare:
    input:
        data=rules.dem_packing.output.data,
    output:
        restart=f"{RESULTS}/{{case}}/dem/level_00.restart",
        snapshot=f"{RESULTS}/{{case}}/dem/snap_00.h5",
        liggghts_log=f"{RESULTS}/{{case}}/dem/liggghts_00.log",
        deck=f"{RESULTS}/{{case}}/dem/deck_00.in",
    params:
        dem=lambda w: dem_protocol(w.case),
        version=VERSION,
        stage="dem",
    threads: lambda w: case_cfg(w.case, "dem")["ranks"]
    resources:
        mem_mb=lambda w, threads: dem_mem_mb(w.case, threads),
    priority: DEM_PRIORITY
    log:
        f"{LOGS}/dem/{{case}}/level_00.log",
    script:
        "../scripts/dem_prepare.py"


def previous_restart(w):
    return f"{RESULTS}/{w.case}/dem/level_{int(w.level) - 1:02d}.restart"


def previous_snapshot(w):
    return f"{RESULTS}/{w.case}/dem/snap_{int(w.level) - 1:02d}.h5"


rule dem_level:
    # never level 00 (dem_prepare's): a cluster job (--allowed-rules dem_level) must not
    # take dem_level for the producer of its own input level_00.restart
    wildcard_constraints:
        level=r"(?!00)\d\d",
    input:
        restart=previous_restart,
        snapshot=previous_snapshot,
    output:
        restart=f"{RESULTS}/{{case}}/dem/level_{{level}}.restart",
        snapshot=f"{RESULTS}/{{case}}/dem/snap_{{level}}.h5",
        liggghts_log=f"{RESULTS}/{{case}}/dem/liggghts_{{level}}.log",
        deck=f"{RESULTS}/{{case}}/dem/deck_{{level}}.in",
    params:
        dem=lambda w: dem_protocol(w.case),
        snapshot=lambda w: snapshot_info(w.case, w.level),
        version=VERSION,
        stage="dem",
    threads: lambda w: case_cfg(w.case, "dem")["ranks"]
    resources:
        mem_mb=lambda w, threads: dem_mem_mb(w.case, threads),
    priority: DEM_PRIORITY
    log:
        f"{LOGS}/dem/{{case}}/level_{{level}}.log",
    script:
        "../scripts/dem_level.py"


def removal_parent_snapshots(w):
    cfg = case_cfg(w.case)
    parent = cfg["parent"]
    levels = {s.level for s in snapshots_of(w.case)}
    return [dem_snapshot(parent, f"{lvl:02d}") for lvl in sorted(levels)]


rule dem_removal_sets:
    input:
        removal_parent_snapshots,
    output:
        f"{RESULTS}/{{case}}/dem/removal_sets.h5",
    params:
        removal=lambda w: case_cfg(w.case)["removal"],
        version=VERSION,
        stage="dem",
    priority: DEM_PRIORITY
    log:
        f"{LOGS}/dem/{{case}}/removal_sets.log",
    script:
        "../scripts/dem_removal_sets.py"


rule dem_remove:
    input:
        sets=f"{RESULTS}/{{case}}/dem/removal_sets.h5",
        parent=lambda w: dem_snapshot(case_cfg(w.case)["parent"], w.level),
    output:
        f"{RESULTS}/{{case}}/dem/snap_{{level}}r{{removal_set}}.h5",
    params:
        version=VERSION,
        stage="dem",
    priority: DEM_PRIORITY
    log:
        f"{LOGS}/dem/{{case}}/snap_{{level}}r{{removal_set}}.log",
    script:
        "../scripts/dem_remove.py"


ruleorder: dem_remove > dem_level
