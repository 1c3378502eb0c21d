"""Rule pore_geometry: rule-I grid -> flow domain of each axis (trim, pad, connectivity)."""

from flowup.io import provenance
from flowup.pore import POROSITY_STEPS, pore_geometry
from flowup.pore.cleanup import clean_domain
from flowup.pore.io import SNAPSHOT_ATTRS, read_solid, write_fluid
from flowup.viz import write_stage_viewables
from flowup.workflow_log import script_log

sm = snakemake  # noqa: F821 (injected by Snakemake)
log = script_log(sm)
cfg = dict(sm.params.pore)
grid = read_solid(sm.input[0])
attrs = {k: grid.attrs[k] for k in SNAPSHOT_ATTRS if k in grid.attrs}
attrs["grid_n"] = int(cfg["grid_n"])
for axis, target in sm.output.items():
    dom = pore_geometry(
        grid.solid, axis, trim_fraction=cfg["trim"], pad_fraction=cfg["pad"],
        dead_ends=cfg["dead_ends"], grid_n=cfg["grid_n"],
        label=f"{sm.input[0]}, axis {axis}",
    )
    dom = clean_domain(
        dom, cfg["cleanup"], voxels_per_diameter=grid.voxels_per_diameter,
        label=f"case {sm.wildcards.case!r}, snapshot {sm.wildcards.snap} ({sm.input[0]})",
    )
    log.info("axis %s: trim %d cells per face, pad %d layers, domain %s, sample %s", axis,
             dom.trim_cells, dom.pad_cells, dom.fluid.shape, dom.sample_shape)
    for step in POROSITY_STEPS:
        log.info("porosity %-16s %.6f", step, dom.porosity[step])
    log.info("isolated fluid cells removed: %d; dead-end cells (%s): %d", dom.n_isolated,
             dom.dead_ends, dom.n_dead_end)
    log.info("clean-up %s (%.1f voxels per diameter): %d cells closed, %d in dead pores",
             dom.cleanup, grid.voxels_per_diameter, dom.n_cleanup_closed, dom.n_dead_pore)
    write_fluid(
        target, dom, grid.voxel_size, grid.origin, attrs=attrs,
        provenance_attrs=provenance(
            case=sm.wildcards.case, wildcards={**dict(sm.wildcards.items()), "axis": axis},
            config=cfg,
        ),
    )
    log.info("wrote %s", target)
for xdmf in write_stage_viewables(sm.config, "pore", sm.output):
    log.info("ParaView: %s", xdmf)
