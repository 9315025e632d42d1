# The scene of Fig. 3 of Jop, Forterre & Pouliquen, Nature 441, 727 (2006): glass beads (d = 0.53 mm,
# phi = 0.6) flowing on a static heap between rough sidewalls W = 142 d apart, free surface at 22.6 deg.
# The paper used a 71 x 80 grid over the full width; here the half channel (mirror symmetry about the
# centre plane) is solved on 36 x 80 cells, i.e. 72 x 80 over the full width.
# Paper: Q* = 15.2; this run gives Q* = 19.07, the bulk flux (1/W) int int u dy dz, on the default
# discretisation (solver.discretization: auto takes p1_dual here: 0.30 % from the grid limit 19.013;
# --set solver.discretization=fv gives 19.67, +3.4 %, the FV reference of docs/numerics.md,
# discretization.md and performance.md, measured before auto was the default). The paper's number follows another
# convention, sqrt(phi) times the bulk flux (the grain flux of the flow that one density in both P and I
# gives; docs/heap.md, "The paper's Q*: which convention"):
#   --set geometry.flux_convention=jop2006      gives Q* = 14.77 (-2.8 %; grid-converged 14.73, -3.1 %;
#                                               on fv 15.23, +0.2 %)
# and its inverse mode finds 15.2 at 22.62 deg (the paper: 22.6; fv: 22.598), where in the bulk
# convention (--set geometry.theta_deg=null --set geometry.Q_star=15.2) 15.2 is found at 22.45 deg
# (fv: 22.43 deg), below the paper's slope.
material:
  d: 0.53e-3          # grain diameter [m]
  rho_s: 2500.0       # grain density [kg/m^3]
  phi: 0.6            # solid volume fraction [-]
rheology:
  model: mu_i
  mu_s: 0.38186       # tan(20.9 deg)
  mu_2: 0.64347       # tan(32.76 deg)
  I0: 0.279
  regularization:
    kind: bercovier_engelman
    scale: 1.0e-6     # eps in units of sqrt(g/d); the error it causes is reported (regularization_error)
geometry:
  kind: heap
  width: 0.07526      # W = 142 d [m]
  theta_deg: 22.6     # imposed slope; give flow_rate [m^2/s] or Q_star instead to find the slope
  symmetry: true      # half channel; diagnostics always describe the full channel
  flux_convention: bulk   # Q = (1/W) int int u dy dz; jop2006 (sqrt(phi) Q) is the paper's Q*, grains is phi Q
  # depth: omitted = automatic (deepened until a static zone separates the flow from the base)
solver:
  backend: fipy
  strategy: newton
  cells: [72, 80]     # [n_y over the full width, n_z]
  rtol: 1.0e-8
  continuation: [1.0e-2, 1.0e-4]   # two large steps down to eps, in units of sqrt(g/d)
  level_rtol: 0.1
output:
  path: jop2006_fig3.h5
