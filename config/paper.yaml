# `make paper`: the paper-size run of all six cases, layered over config/cases.yaml
# (snakemake --configfile config/paper.yaml merges these keys into it):
profile: paper               # ~12 000 spheres (C: ~24 000), 200^3 grid
# ParaView sidecars of the 321 Stokes solves would take ~0.2 GB each (~64 GB): off.
# `flowup viz results/A/flow/stokes_01_x.h5` makes one afterwards.
viewable: {dem: true, pore: true, flow: false}
cases:
  A:
    # The Richardson study solves on round(200 * ratio)^3: at ratio 2 (400^3) the solver's
    # memory estimate is ~32 GB, above flow.mem_limit_mb (8 GB) and a 24 GB machine, so the
    # paper run leaves it off. On a bigger node: {snapshots: ["01"], ratio: 2.0} and raise
    # flow.mem_limit_mb; ratio 1.25 (250^3, ~8 GB) is the largest that fits 8 GB.
    richardson: {snapshots: []}
# Solver stop at the true relative residual 1e-6 instead of 1e-8: K changes by < 1e-8
# (docs/flow.md, "Tolerance against K accuracy": K's error is ~0.07 x the residual) and
# each 200^3 solve saves ~15 % of its Krylov time. Merged into cases.yaml's defaults.
defaults:
  flow: {tolerance: 1.0e-6}
