# mu(I) against a Newtonian film down a rough incline, across the slopes where mu(I) flows and one
# beyond its critical angle arctan(mu_2) = 32.76 deg (recorded as no_steady_flow, the others go on).
# Each mu(I) row carries its exact Bagnold values (surface_velocity_exact, flow_rate_exact, l2_error).
#   rheoflow study configs/studies/incline_slopes.yaml -o out/incline_slopes
name: incline_slopes
description: mu(I) and Newtonian films against slope
base:
  material: {d: 0.53e-3, rho_s: 2500.0, phi: 0.6}
  geometry: {kind: inclined_plane, depth: 0.01}
  solver: {cells: 200}
sweep:
  product:
    rheology.model: [mu_i, newtonian]
    geometry.theta_deg: [21.5, 22.0, 23.0, 24.0, 25.0, 27.0, 29.0, 31.0, 34.0]
models:
  newtonian: {rheology: {viscosity: 0.5}}   # [Pa s]
plots:
  - {x: geometry.theta_deg, y: [Q_star, surface_velocity], group_by: rheology.model, logy: true}
  - {profile: u, group_by: rheology.model}
