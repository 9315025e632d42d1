# The top plate of a gravity-loaded plane-shear cell starts moving at t = 0: the shear band forms
# under it and the flow relaxes to the steady localised profile.
rheology:
  model: mu_i
geometry:
  kind: simple_shear
  gap: 0.01
  pressure: 100.0
  wall_velocity: 0.05
  gravity: true
solver:
  backend: fipy_transient
  cells: 100
  t_end: 20.0
  output_times: [0.001, 0.01, 0.1, 1.0]
