# Grid-converged K at the paper's size, layered over config/paper.yaml:
#   snakemake --cores 2 --configfile config/paper.yaml config/converged.yaml
# The cut-cell boundary (exact sphere walls, pressure cells and open faces from the DEM
# spheres; docs/flow.md "Cut-cell continuity") on half the paper's grid: on the paper-size
# case A its K at 100^3 (4.5 voxels per diameter) is within 0.14 % of its 200^3 value,
# where the staircase K at 200^3 is still ~10 % high, and a 100^3 solve takes ~1/4 of the
# time and memory of a staircase 200^3 one. It writes to results/ like every run: use its
# own working copy to keep a paper run's results beside it.
profiles:
  paper:
    grid_n: 100
    # cut cells need the eq19 upscaling (the hybge-flow3d formula is defined on the rule-I
    # mask and refuses them; docs/upscale.md "Conventions")
    conventions: as-printed
defaults:
  flow: {boundary: cutcell}
cases:
  A:
    # the run's own check of its grid: snapshot 01 again at 200^3 (K with its Richardson
    # estimate in results/A/richardson/; ~3 GB, ~2 min per direction)
    richardson: {snapshots: ["01"], ratio: 2.0}
    # the conventions comparison needs the hybge-flow3d formula, which cut cells cannot use
    comparison: {snapshots: []}
