# The split-bottom Couette cell of Fenistein & van Hecke, Nature 425, 256 (2003) against the measured laws
# of Fenistein, van de Meent & van Hecke, PRL 92, 094301 (2004): (R_s - R_c)/R_s = (H/R_s)^2.5 and
# W ~ H^(2/3) d^(1/3) (docs/cylindrical.md, "Split-bottom Couette cell"):
#   rheoflow study configs/studies/split_bottom_couette.yaml -o out/split_bottom_couette --workers 1
#   python benchmarks/split_bottom_couette.py out/split_bottom_couette   # convergence, fits, figure
# Glass beads (d = 0.3 mm) between a rough inner cylinder (R_i = 65 mm) and the outer wall (R_o = 105 mm),
# the bottom split at R_s = 85 mm, 0.16 rad/s (configs/split_bottom/fenistein2003_couette.yaml); fill
# heights H = 10-45 mm (H/R_s = 0.12-0.53; the measured centre reaches the inner cylinder near H = 48 mm).
# Every H on grids doubling radially, [n_r, n_z] = 64 x 32, 128 x 64, 256 x 128, 512 x 256 for mu(I)
# (dr = 0.625 ... 0.078 mm over the 40 mm gap, dz = H/n_z) and 64 x 32, 128 x 64, 256 x 64, 512 x 64 for
# NGF (its width depends on dr alone: 256 x 64 and 256 x 128 agree to 0.1 % at H = 10 and 40 mm), so that
# the script can check each point's grid convergence (the two finest grids within 2 % in W and in
# R_s - R_c). The finest grids only for a subset of H: NGF 512 x 64 takes 2-20 min here (84-200 Newton
# iterations), mu(I) 512 x 256 about 4 min; run serially on the shared 2-core machine (--workers 1).
name: split_bottom_couette
description: split-bottom Couette cell (Fenistein & van Hecke 2003), band centre and width against fill height
base: ../split_bottom/fenistein2003_couette.yaml
sweep:
  zip:   # one case per column (law, grid, fill height [m]); each line below is one grid's cases
    rheology.model: [mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i,
                     mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i,
                     mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i, mu_i,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity, nonlocal_fluidity,
                     mu_i, mu_i, mu_i]
    solver.cells: [[64, 32], [64, 32], [64, 32], [64, 32], [64, 32], [64, 32], [64, 32], [64, 32],
                   [128, 64], [128, 64], [128, 64], [128, 64], [128, 64], [128, 64], [128, 64], [128, 64],
                   [256, 128], [256, 128], [256, 128], [256, 128], [256, 128], [256, 128], [256, 128], [256, 128],
                   [64, 32], [64, 32], [64, 32], [64, 32],
                   [64, 32], [64, 32], [64, 32], [64, 32],
                   [128, 64], [128, 64], [128, 64], [128, 64],
                   [128, 64], [128, 64], [128, 64], [128, 64],
                   [256, 64], [256, 64], [256, 64], [256, 64],
                   [256, 64], [256, 64], [256, 64], [256, 64],
                   [512, 64], [512, 64], [512, 64], [512, 64],
                   [512, 256], [512, 256], [512, 256]]
    geometry.fill_height: [0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045,
                           0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045,
                           0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.045,
                           0.01, 0.015, 0.02, 0.025,
                           0.03, 0.035, 0.04, 0.045,
                           0.01, 0.015, 0.02, 0.025,
                           0.03, 0.035, 0.04, 0.045,
                           0.01, 0.015, 0.02, 0.025,
                           0.03, 0.035, 0.04, 0.045,
                           0.01, 0.02, 0.03, 0.04,
                           0.01, 0.03, 0.045]
models:   # mu(I) on FV, as docs/cylindrical.md measured it: a grid sequence must not cross the 40,000 cells
  # where solver.discretization: auto switches from p1_dual to fv (NGF is FV anyway)
  mu_i: {solver: {discretization: fv}}
plots:   # the finest grid that every H has, per law (docs/cylindrical.md draws the converged points)
  - {x: fill_ratio, y: [centre_shift, band_width_over_d, band_width_scaled], reference: [centre_shift_measured],
     group_by: rheology.model, where: {rheology.model: mu_i, solver.cells: [256, 128]}, name: couette_laws_mu_i}
  - {x: fill_ratio, y: [centre_shift, band_width_over_d, band_width_scaled], reference: [centre_shift_measured],
     group_by: rheology.model, where: {rheology.model: nonlocal_fluidity, solver.cells: [256, 64]},
     name: couette_laws_ngf}
