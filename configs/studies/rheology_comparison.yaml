# One incline and one heap under four laws with matched parameters: how the laws differ.
#   rheoflow study configs/studies/rheology_comparison.yaml -o out/rheology_comparison
#
# Matching (glass beads of Jop, Forterre & Pouliquen, Nature 441, 727 (2006): d = 0.53 mm,
# rho_s = 2500 kg/m^3, phi = 0.6), chosen at a reference pressure P_ref = rho g cos(23 deg) h/2 =
# 68 Pa, the mid-depth of the 10 mm incline layer:
# - mu_i: the paper's mu_s = tan 20.9 deg, mu_2 = tan 32.76 deg, I0 = 0.279.
# - mu_i_regularized (Barker & Gray, J. Fluid Mech. 828, 5 (2017)): the same mu_s, mu_2, I0, with its
#   default alpha = 1.9, mu_inf = 0.05; no yield stress, so static zones creep.
# - drucker_prager: the same static friction mu_s, no cohesion, and the constant viscosity eta_N equal
#   to the low-rate limit of mu(I)'s rate part at P_ref, (mu_2 - mu_s) d sqrt(rho_s P_ref) / I0 = 0.20 Pa s.
# - bingham: the yield stress mu_s P_ref = 26 Pa (pressure-independent) and the same 0.20 Pa s.
# The slope is 23 deg, between arctan(mu_s) and arctan(mu_2); the heap is the paper's W = 142 d.
# The heap's depth is fixed (not searched) so that every law is solved on the same domain: laws
# without a pressure-dependent yield stress show it. mu_i_regularized has no yield stress, so its
# static zone creeps (creep, not a static heap); Bingham's yield stress does not grow with depth, so
# its heap yields down to the base (base_limited = True): no static heap exists under that law.
name: rheology_comparison
description: four laws, one incline and one heap, matched parameters
base:
  material: {d: 0.53e-3, rho_s: 2500.0, phi: 0.6}
  geometry: {theta_deg: 23.0}
sweep:
  zip:                     # the scene and its depth step together: the incline's layer is 10 mm deep;
    geometry.kind: [inclined_plane, heap]        # the heap's domain is W = 142 d deep, the depth
    geometry.depth: [0.01, 0.07526]              # mu_i's automatic search picks (domain_depth)
  product:
    rheology.model: [mu_i, mu_i_regularized, drucker_prager, bingham]
models:
  mu_i: {rheology: {mu_s: 0.38186, mu_2: 0.64347, I0: 0.279}}
  mu_i_regularized: {rheology: {mu_s: 0.38186, mu_2: 0.64347, I0: 0.279, alpha: 1.9, mu_inf: 0.05}}
  drucker_prager: {rheology: {mu_s: 0.38186, cohesion: 0.0, viscosity: 0.20}}
  bingham: {rheology: {yield_stress: 26.0, plastic_viscosity: 0.20}}
plots:
  - {x: rheology.model, y: [flow_rate, Q_star], group_by: geometry.kind, logy: true}
  - {profile: u, group_by: rheology.model, where: {geometry.kind: inclined_plane}, name: incline_u}
  - {profile: u, group_by: rheology.model, where: {geometry.kind: heap}, name: heap_surface_u}
