# mu(I) layer started from rest on a 25 deg incline: it relaxes to the Bagnold profile on the time
# scale (h/d)^1.5 sqrt(d/g) (here 7.35 ms x 18.9^1.5 = 0.60 s); 99 % of the surface velocity after
# about 4.2 such units (2.5 s). Stops at steady state (relative steady residual 1e-9) or at t_end.
rheology:
  model: mu_i
  regularization:
    scale: 1.0e-6
geometry:
  kind: inclined_plane
  theta_deg: 25.0
  depth: 0.01         # [m]
solver:
  backend: fipy_transient
  scheme: bdf2
  cells: 100
  t_end: 30.0         # [s], about 50 time units
  output_times: [0.0, 0.3, 0.6, 1.2, 2.4, 4.8]
  time_rtol: 1.0e-5
  steady_rtol: 1.0e-9
