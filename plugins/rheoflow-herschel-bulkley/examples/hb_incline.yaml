# A Herschel-Bulkley film down a 25 degree incline: plug of tau_y/(rho g sin theta) = 1.6 mm on top.
rheology:
  model: herschel_bulkley
  yield_stress: 10.0     # Pa
  consistency: 5.0       # Pa s^n
  n: 0.5
  regularization: {kind: bercovier_engelman, scale: 1.0e-4}
geometry:
  kind: inclined_plane
  theta_deg: 25.0
  depth: 0.01            # m
solver:
  cells: 200
  rtol: 1.0e-9
