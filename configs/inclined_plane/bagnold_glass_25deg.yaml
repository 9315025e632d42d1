# Steady mu(I) flow of glass beads down a rough incline at 25 deg: the Bagnold profile.
# Jop, Forterre & Pouliquen, Nature 441, 727 (2006); every value here is also rheoflow's default.
material:
  d: 0.53e-3        # grain diameter [m]
  rho_s: 2500.0     # grain density [kg/m^3]
  phi: 0.6          # solid volume fraction [-]
rheology:
  model: mu_i
  mu_s: 0.38186     # tan(20.9 deg)
  mu_2: 0.64347     # tan(32.76 deg)
  I0: 0.279
  regularization:
    kind: bercovier_engelman
    scale: 1.0e-6   # in units of sqrt(g/d)
geometry:
  kind: inclined_plane
  theta_deg: 25.0
  depth: 0.01       # [m], about 19 grain diameters
solver:
  backend: fipy
  strategy: newton
  cells: 200
  rtol: 1.0e-10
