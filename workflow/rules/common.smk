# Helpers shared by every rule file: validated, resolved cases and the target lists.
import os

from snakemake.utils import validate

import flowup
import flowup.config as fcfg

os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

# flowup's own validation first: its messages name the case and the key.
try:
    CASES = fcfg.resolve_cases(config)
except fcfg.ConfigError as exc:
    raise WorkflowError(str(exc)) from None
validate(config, "../schemas/config.schema.yaml")

VERSION = flowup.__version__
# Memory floor of a one-CPU Python job, MB: the rule's script with numpy/scipy/h5py (175-325
# MB measured) plus, on a cluster, Snakemake inside the job (~190 MB); SLURM's --mem counts
# both (docs/cluster.md, "Measured run"). Each rule adds its arrays on top.
PYTHON_JOB_MB = 600
# Scheduling: the DEM chains first (each level waits for the one before, so a case's chain
# is the critical path of its solves; left behind ready solves, the last chain of the paper
# run would start its solves late), then the geometries each snapshot unlocks; the solves
# and the upscaling take their order from flow.smk.
DEM_PRIORITY = 1_000_000
PORE_PRIORITY = DEM_PRIORITY - 1
RESULTS = "results"
LOGS = "logs"
AXES = ("x", "y", "z")
DEM_CASES = [c for c, v in CASES.items() if v["kind"] == "dem"]
DERIVED_CASES = [c for c, v in CASES.items() if v["kind"] == "derived"]


wildcard_constraints:
    case="|".join(re.escape(c) for c in CASES),
    level=r"\d\d",
    snap=r"\d\d(r\d)?",
    axis="x|y|z",
    removal_set=r"\d",
    grid=r"\d+",


def case_cfg(case, section=None):
    """Resolved config of a case (or one section of it): rules pass only what they use."""
    cfg = CASES[case]
    return cfg if section is None else cfg[section]


def snapshots_of(case):
    return fcfg.snapshots(CASES[case], CASES)


def snaps(case):
    return [s.snap for s in snapshots_of(case)]


def snapshot_info(case, snap):
    for s in snapshots_of(case):
        if s.snap == snap:
            return {"snap": s.snap, "level": s.level, "load_kpa": s.load_kpa,
                    "branch": s.branch, "removal_set": s.removal_set}
    raise WorkflowError(f"case {case!r}: no snapshot {snap!r} (has {snaps(case)})")


def axes_of(case):
    return CASES[case]["flow"]["axes"]


def n_levels(case):
    return len(CASES[case]["dem"]["loads_kpa"])


def dem_snapshot(case, snap):
    """Snapshot file of a geometry (plain DEM level or derived removal set)."""
    return f"{RESULTS}/{case}/dem/snap_{snap}.h5"


# One chain of rules (pore.smk, flow.smk, upscale.smk) serves every pore -> flow -> upscale
# chain; the wildcard `chain` is its path prefix under results/{case}/:
#   ""                            the main chain
#   "richardson/n{grid}/"         the fine grid of the Richardson study (richardson.smk)
#   "comparison/{conv}/n{grid}/"  one convention of the comparison study (comparison.smk);
#                                 its rule-I grid (no convention changes the voxels) is under
#                                 "comparison/n{grid}/", unless another chain has that grid.
# Only the resolved config differs between chains (chain_cfg): the scripts are the same.
CONVENTION_NAMES = "|".join(re.escape(c) for c in fcfg.CONVENTIONS)
CHAINS = rf"(richardson/n\d+/|comparison/({CONVENTION_NAMES})/n\d+/)?"
SOLID_CHAINS = r"(richardson/n\d+/|comparison/n\d+/)?"


def chain_cfg(w):
    """Resolved config of the case w.case in the chain w.chain: the case itself, the case
    on the grid n{grid}, or under the conventions {conv} on that grid."""
    cfg = CASES[w.case]
    if not w.chain:
        return cfg
    m = re.fullmatch(r"(richardson|comparison)(?:/(?P<conv>[^/]+))?/n(?P<grid>\d+)/", w.chain)
    if m["conv"]:
        return fcfg.with_conventions(cfg, m["conv"], int(m["grid"]))
    return dict(cfg, pore=dict(cfg["pore"], grid_n=int(m["grid"])))


def chain_file(w, path):
    """A file of the chain of job w: results/{case}/{chain}{path}."""
    return f"{RESULTS}/{w.case}/{w.chain}{path}"


def chain_solid(w):
    """Rule-I grid a chain's flow domains come from. A comparison chain takes the grid of
    the main or the Richardson chain when that has the same grid_n (flowup.config)."""
    if not w.chain.startswith("comparison/"):
        return chain_file(w, f"pore/solid_{w.snap}.h5")
    prefix = fcfg.solid_chain(CASES[w.case], chain_cfg(w)["pore"]["grid_n"], w.snap)
    return f"{RESULTS}/{w.case}/{prefix}pore/solid_{w.snap}.h5"


def all_targets():
    targets = []
    for case in CASES:
        targets.append(f"{RESULTS}/{case}/fit/table.csv")
        targets.append(f"{RESULTS}/{case}/fit/ck_fit.json")
        if CASES[case]["richardson"]["snapshots"]:
            targets.append(f"{RESULTS}/{case}/richardson/estimate.csv")
        if CASES[case]["comparison"]["snapshots"]:
            targets.append(f"{RESULTS}/{case}/comparison/table.csv")
        targets += kept_fields_targets(case)
    targets += biot_targets()
    targets += report_targets()
    return targets


def kept_fields_targets(case):
    """Full Stokes fields kept for the snapshots of flow.keep_fields (rule flow_keep_fields)."""
    return [f"{RESULTS}/{case}/flow/fields_{snap}_{a}.h5"
            for snap in fcfg.kept_snapshots(CASES[case], CASES) for a in axes_of(case)]


def disk_check():
    """Stop before the first job when the missing artifacts would not fit into the free
    space of results/ (flowup.disk; top-level key disk_check)."""
    import shutil

    from snakemake.logging import logger

    from flowup import disk

    if not config.get("disk_check", True):
        return
    planned = disk.planned_artifacts(CASES, fcfg.viewable(config))
    existing = [p.path for p in planned if os.path.exists(f"{RESULTS}/{p.path}")]
    est = disk.estimate(planned, existing)
    where = RESULTS if os.path.isdir(RESULTS) else "."
    free = shutil.disk_usage(where).free
    message = disk.check_free_space(est, free, f"{RESULTS}/")
    if message:
        raise WorkflowError(message)
    logger.info(f"disk check: about {disk.human(est.required)} still to write "
                f"({est.n_artifacts} artifacts), {disk.human(free)} free in {RESULTS}/")


onstart:
    disk_check()
