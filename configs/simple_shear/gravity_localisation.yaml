# Plane shear with gravity across the gap: P = P_top + rho g (H - z) grows downward, mu = tau/P falls,
# and the shear localises in a band under the moving top plate (1-D mesh problem, Newton).
rheology:
  model: mu_i
  regularization:
    scale: 1.0e-8     # in units of sqrt(g/d)
geometry:
  kind: simple_shear
  gap: 0.01           # [m], about 19 grains
  pressure: 100.0     # [Pa] on the top plate
  wall_velocity: 0.05 # [m/s]
  gravity: true
solver:
  backend: fipy
  cells: 200
