# The split-bottom band width against the drive rate (issue 23; docs/cylindrical.md, "Rate dependence of
# the band width"). Fenistein & van Hecke (Nature 425, 256 (2003)) found the band's centre and width
# independent of the rotation rate over the slow rates they used (0.16 rad/s in the Couette cell). Local
# mu(I) has no rate-independent band: its width is set by the inertial number the drive imposes,
# I ~ Omega d / sqrt(P/rho_s). NGF's band carries the cooperativity length A d and its creep, which do not
# scale with the rate. Same cell, fill height (H = 30 mm) and grids as configs/studies/split_bottom.yaml
# (mu(I) 224 x 40, NGF 96 x 32), four rates from 0.05 to 5 rad/s:
#   rheoflow study configs/studies/split_bottom_rate.yaml -o out/split_bottom_rate
name: split_bottom_rate
description: split-bottom band width against the disc rate, mu(I) and NGF (H = 30 mm)
base:
  material: {d: 0.53e-3, rho_s: 2500.0, phi: 0.6}
  geometry: {kind: split_bottom, radius: 0.14, disc_radius: 0.095, fill_height: 0.03}
  solver: {rtol: 1.0e-8}
sweep:
  product:
    rheology.model: [mu_i, nonlocal_fluidity]
    geometry.disc_angular_velocity: [0.05, 0.16, 0.5, 5.0]   # [rad/s]; the experiments' 0.16
models:
  mu_i: {solver: {cells: [224, 40], discretization: fv}}   # as docs/cylindrical.md measured it (auto: p1_dual)
  nonlocal_fluidity: {solver: {cells: [96, 32]}}
plots:
  - {x: geometry.disc_angular_velocity, y: [band_width_scaled, centre_shift], group_by: rheology.model,
     logx: true, name: split_bottom_rate}
