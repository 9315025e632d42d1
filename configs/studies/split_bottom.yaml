# The split-bottom cell against the measured laws of Fenistein & van Hecke, Nature 425, 256 (2003) and
# Fenistein, van de Meent & van Hecke, PRL 92, 094301 (2004) (docs/cylindrical.md, docs/physics.md 11):
#   rheoflow study configs/studies/split_bottom.yaml -o out/split_bottom
# Glass beads (d = 0.53 mm) in a container of radius R = 140 mm over a disc of radius R_s = 95 mm, fill
# heights H/R_s = 0.105 ... 0.63. Both sides of the laws are diagnostics of every case:
# - band centre: centre_shift = 1 - R_c/R_s against centre_shift_measured = (H/R_s)^2.5;
# - band width: band_width_scaled = W / (d^(1/3) H^(2/3)), constant under the measured scaling
#   W ~ d^(1/3) H^(2/3), and band_width_over_d = W/d.
# mu(I) has no length scale: its band is a few grains wide (it needs the finer radial grid, dr = 0.6 mm);
# NGF's is tens of grains (dr = 1.5 mm resolves it; its coupled solve is the slow one, see
# docs/performance.md).
name: split_bottom
description: split-bottom band centre and width, mu(I) and NGF against the measured laws
base:
  material: {d: 0.53e-3, rho_s: 2500.0, phi: 0.6}
  geometry: {kind: split_bottom, radius: 0.14, disc_radius: 0.095, disc_angular_velocity: 0.5}
  solver: {rtol: 1.0e-8}
sweep:
  product:
    rheology.model: [mu_i, nonlocal_fluidity]
    geometry.fill_height: [0.01, 0.02, 0.03, 0.04, 0.05, 0.06]   # [m]
models:
  mu_i: {solver: {cells: [224, 40], discretization: fv}}   # as docs/cylindrical.md measured it (auto: p1_dual)
  nonlocal_fluidity: {solver: {cells: [96, 32]}}
plots:
  - {x: fill_ratio, y: [centre_shift, band_width_over_d, band_width_scaled], reference: [centre_shift_measured],
     group_by: rheology.model, name: split_bottom_laws}
  - {profile: surface_omega, group_by: rheology.model, where: {geometry.fill_height: 0.03}, name: surface_omega}
