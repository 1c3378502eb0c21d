# Paper Example 6.1/6.2 (Table 3 row alpha_CK = 0): injection f = 10 on (0.2, 0.4) for
# t <= 3, then free drainage through x = 0.  lambda = 2.8846e7 (Table 1; the 2.8446e7 in
# the text of Example 6.1 is a typo: only 2.8846e7 reproduces Table 3).
name: ex61_ck0
description: "Example 6.1, kappa = kappa0 (eta/0.35)^0, M = 50, tau = 0.01"
length: 1.0            # m, domain (0, L)
M: 50                  # cells
tau: 0.01              # s, time step
t_end: 10.0            # s (1000 steps; T_eq ~ 8.6)
lambda: 2.8846e+7      # Pa
mu: 1.9231e+7          # Pa
alpha: 1.0             # Biot coefficient
c0: 1.0e-6             # 1/Pa, specific storage
mu_f: 1.0e-3           # Pa s, fluid viscosity
kappa0: 1.0e-9         # m^2, permeability at eta_ref
eta0: 0.35             # initial porosity
source: {x0: 0.2, x1: 0.4, rate: 10.0, t_off: 3.0}   # m, m, 1/s, s
permeability: {model: carman_kozeny, exponent: 0, eta_ref: 0.35}
picard: {enabled: false, tol: 1.0e-12, max_iter: 50}
output: {every: 50, times: [0.2, 3.0, 5.0]}
p_eq: 1.0              # Pa, equilibrium threshold for T_eq
