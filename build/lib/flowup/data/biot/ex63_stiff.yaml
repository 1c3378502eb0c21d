# Paper Example 6.3 (Table 4, lambda2 = 6.0e+7 Pa, mu2 = 4.0e+7 Pa), alpha_CK = 7.
# As described in the text (setup of Example 6.1, eta(0) = 0.35).  The printed Table 4
# row does NOT follow from this: its eta columns (and u, p) are reproduced only with
# eta(0) = eta_ref = 0.5, see ex63_stiff_eta050.yaml and docs/biot.md.
name: ex63_stiff
description: "Example 6.3 stiffness variant lambda2/mu2, eta0 = 0.35"
length: 1.0            # m
M: 50
tau: 0.01              # s
t_end: 10.0            # s
lambda: 6.0e+7      # Pa
mu: 4.0e+7          # Pa
alpha: 1.0
c0: 1.0e-6             # 1/Pa
mu_f: 1.0e-3           # Pa s
kappa0: 1.0e-9         # m^2
eta0: 0.35             # initial porosity
source: {x0: 0.2, x1: 0.4, rate: 10.0, t_off: 3.0}
permeability: {model: carman_kozeny, exponent: 7, eta_ref: 0.35}
output: {every: 50, times: [0.2, 3.0, 5.0]}
