# Grid-converged K at the paper's size, layered over config/paper.yaml:
#   snakemake --cores 2 --configfile config/paper.yaml config/converged.yaml
# The cut-cell boundary (exact sphere walls, pressure cells and open faces from the DEM
# spheres; docs/flow.md "Cut-cell continuity") on half the paper's grid (C: the same voxels
# per diameter, 126^3): on the paper-size
# case A its K11 at 100^3 (4.5 voxels per diameter) lies 0.2-1.2 % below its 200^3 value
# at all 19 load levels, where the staircase K11 at 200^3 is still ~10 % high, and a 100^3
# solve takes ~1/4 of the time and memory of a staircase 200^3 one (docs/flow.md, "Over
# the 19 load levels"; the exponent alpha1 keeps ~0.15 of grid error). It writes to results/ like every run: use its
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
    # estimate in results/A/richardson/; ~3 GB and 1.5-5 min per direction)
    richardson: {snapshots: ["01"], ratio: 2.0}
    # the conventions comparison needs the hybge-flow3d formula, which cut cells cannot use
    comparison: {snapshots: []}
  C:
    # C's spheres are 0.794 times A's: 100^3 gives it 3.6 voxels per diameter, where its K
    # lay 3.4-3.7 % below 200^3 (snapshot 01, measured 2026-12-24); 126^3 gives it A's 4.5
    # voxels per diameter, and the same check as A's: snapshot 01 again at 200^3
    pore: {grid_n: 126}
    richardson: {snapshots: ["01"], grid_n: 200}
