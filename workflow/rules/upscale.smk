# Upscaling stage (paper §5): inset, bisect, Darcy's law -> conductivity tensor K
# (flowup.upscale, docs/upscale.md).


def upscale_cells(w):
    """Cells of one padded flow domain (bounded by N^3 (1 + pad))."""
    pore = chain_cfg(w)["pore"]
    return int(int(pore["grid_n"]) ** 3 * (1 + pore["pad"]))


def upscale_mem_mb(w):
    # one solve in memory at a time: pressure, 3 face arrays, cell velocities, masks
    return PYTHON_JOB_MB + 90 * upscale_cells(w) // 10**6


# Serves every chain (common.smk, `chain`).
rule upscale_K:
    input:
        fields=lambda w: [chain_file(w, f"flow/tmp/fields_{w.snap}_{a}.h5") for a in axes_of(w.case)],
        fluid=lambda w: [chain_file(w, f"pore/fluid_{w.snap}_{a}.h5") for a in axes_of(w.case)],
    output:
        f"{RESULTS}/{{case}}/{{chain}}upscale/K_{{snap}}.h5",
    wildcard_constraints:
        chain=CHAINS,
    # as soon as its solves are done: their temp() fields are deleted after it
    priority: UPSCALE_PRIORITY
    params:
        upscale=lambda w: chain_cfg(w)["upscale"],
        pore=lambda w: chain_cfg(w)["pore"],
        snapshot=lambda w: snapshot_info(w.case, w.snap),
        conventions=lambda w: chain_cfg(w)["conventions"],
        boundary=lambda w: chain_cfg(w)["flow"]["boundary"],
        version=VERSION,
        stage="upscale",
    resources:
        mem_mb=upscale_mem_mb,
    log:
        f"{LOGS}/upscale/{{case}}/{{chain}}K_{{snap}}.log",
    script:
        "../scripts/upscale_K.py"
