# Rate-controlled plane shear of glass beads: one point of the paper's Fig. 1 flow curve.
# Jop, Forterre & Pouliquen, Nature 441, 727 (2006). Without gravity the state is homogeneous, so the
# answer comes from the law itself (0-D reduction, no mesh): I = (V/H) d / sqrt(P/rho_s), tau = mu(I) P.
material:
  d: 0.53e-3        # grain diameter [m]
  rho_s: 2500.0     # grain density [kg/m^3]
  phi: 0.6
rheology:
  model: mu_i
geometry:
  kind: simple_shear
  gap: 0.01           # [m]
  pressure: 100.0     # confining pressure on the top plate [Pa]
  wall_velocity: 0.05 # top-plate velocity [m/s]: |gd| = 5 1/s, I = 0.0133
