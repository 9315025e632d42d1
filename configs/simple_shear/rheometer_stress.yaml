# Stress-controlled plane shear: the shear rate that mu(I) implies at tau/P = 0.45 (0-D reduction).
# Below tau/P = mu_s the answer is static (u = 0 exactly); at or above mu_2 there is no steady state (exit 3).
rheology:
  model: mu_i
geometry:
  kind: simple_shear
  gap: 0.01           # [m]
  pressure: 100.0     # [Pa]
  shear_stress: 45.0  # [Pa]
