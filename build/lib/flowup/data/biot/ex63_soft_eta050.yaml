# Paper Example 6.3 (Table 4, lambda1 = 1.5e+7 Pa, mu1 = 1.0e+7 Pa), alpha_CK = 7.
# Reproduces the printed Table 4 row (lambda1, mu1): it needs eta(0) = eta_ref = 0.5,
# not the 0.35 of Example 6.1 stated in the text (see docs/biot.md).
name: ex63_soft_eta050
description: "Example 6.3 stiffness variant lambda1/mu1, eta0 = 0.50"
length: 1.0            # m
M: 50
tau: 0.01              # s
t_end: 10.0            # s
lambda: 1.5e+7      # Pa
mu: 1.0e+7          # Pa
alpha: 1.0
c0: 1.0e-6             # 1/Pa
mu_f: 1.0e-3           # Pa s
kappa0: 1.0e-9         # m^2
eta0: 0.50             # initial porosity
source: {x0: 0.2, x1: 0.4, rate: 10.0, t_off: 3.0}
permeability: {model: carman_kozeny, exponent: 7, eta_ref: 0.50}
output: {every: 50, times: [0.2, 3.0, 5.0]}
