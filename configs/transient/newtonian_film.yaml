# Newtonian film started from rest on a 25 deg incline (Stokes' first problem in a layer): compare
# the snapshots with the series u_s(z) - sum 2 f h^2/(eta l^3) sin(l z/h) exp(-l^2 nu t/h^2),
# l = (n + 1/2) pi. Viscous time h^2/nu = 0.15 s.
rheology:
  model: newtonian
  viscosity: 1.0      # [Pa s]
geometry:
  kind: inclined_plane
  theta_deg: 25.0
  depth: 0.01         # [m]
solver:
  backend: fipy_transient
  cells: 200
  t_end: 1.0          # [s], about 6.7 viscous times: still 6e-7 of the force from steady
  stop_at_steady: false  # the start-up is the answer: march to t_end (the message says it is not steady)
  output_times: [0.003, 0.015, 0.03, 0.075, 0.15]
