# Flow stage (paper §4): one MAC Stokes solve per geometry and direction.
# Each solve writes its full fields to a temp() file (read by upscale_K, then deleted by
# Snakemake) and a small permanent summary (means, profiles, mid-plane slices); the full
# fields survive only for the snapshots in flow.keep_fields (docs/artifacts.md, "Disk").
from flowup.flow import estimate_memory_bytes


def stokes_mem_mb(w):
    """Scheduler reservation: the solver's memory model for a padded N^3 domain with a
    generous fluid fraction (0.6; unknowns ~ 4 per fluid cell), capped by mem_limit_mb
    (the solver itself fails early above mem_limit_mb, with its exact estimate)."""
    pore, flow = chain_cfg(w)["pore"], chain_cfg(w)["flow"]
    n = int(pore["grid_n"])
    cells = int(n**3 * (1 + pore["pad"]))
    est = estimate_memory_bytes(n_unknowns=int(4 * 0.6 * cells), n_cells=cells) / 2**20
    return int(min(flow["mem_limit_mb"], PYTHON_JOB_MB + est))


def stokes_inputs(w, fluid):
    """The flow domain, plus the DEM snapshot whose spheres the subvoxel and cutcell
    boundaries use."""
    out = {"fluid": fluid}
    if case_cfg(w.case, "flow")["boundary"] in ("subvoxel", "cutcell"):
        out["snapshot"] = dem_snapshot(w.case, w.snap)
    return out


def flow_params(w):
    """The flow section a solve depends on; keep_fields only decides which outputs are
    kept, so it is left out (changing it reruns no solve)."""
    return {k: v for k, v in chain_cfg(w)["flow"].items() if k != "keep_fields"}


# Scheduling order of the solves: the ready solve of the earliest (case, snapshot) runs
# first, and the upscaling of a snapshot (higher still) as soon as its axes are done. So
# only a snapshot or two have temp() fields on disk at a time, instead of a random set of
# partly solved snapshots (measured on the quick run without it: 30 fields alive at once).
SOLVE_ORDER = {cs: i for i, cs in enumerate((c, s) for c in CASES for s in snaps(c))}
UPSCALE_PRIORITY = len(SOLVE_ORDER) + 10


def stokes_priority(w):
    return len(SOLVE_ORDER) - SOLVE_ORDER.get((w.case, w.snap), len(SOLVE_ORDER))


# Serves every chain (common.smk, `chain`); the full fields of the main chain's snapshots
# in flow.keep_fields are kept by flow_keep_fields.
rule flow_stokes:
    input:
        unpack(lambda w: stokes_inputs(w, chain_file(w, f"pore/fluid_{w.snap}_{w.axis}.h5"))),
    output:
        summary=f"{RESULTS}/{{case}}/{{chain}}flow/stokes_{{snap}}_{{axis}}.h5",
        fields=temp(f"{RESULTS}/{{case}}/{{chain}}flow/tmp/fields_{{snap}}_{{axis}}.h5"),
    wildcard_constraints:
        chain=CHAINS,
    priority: stokes_priority
    params:
        flow=flow_params,
        version=VERSION,
        stage="flow",
    resources:
        mem_mb=stokes_mem_mb,
    log:
        f"{LOGS}/flow/{{case}}/{{chain}}stokes_{{snap}}_{{axis}}.log",
    script:
        "../scripts/flow_stokes.py"


rule flow_keep_fields:
    input:
        f"{RESULTS}/{{case}}/flow/tmp/fields_{{snap}}_{{axis}}.h5",
    output:
        f"{RESULTS}/{{case}}/flow/fields_{{snap}}_{{axis}}.h5",
    # run as soon as its solve is done, so that the temp() file goes early
    priority: UPSCALE_PRIORITY
    log:
        f"{LOGS}/flow/{{case}}/fields_{{snap}}_{{axis}}.log",
    script:
        "../scripts/flow_keep.py"
