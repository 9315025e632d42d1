# Executor throughput benchmark (rheoflow bench): eight mu(I) incline cases solved by Picard, about
# 2 s each in one process, enough work per case for the executors' start-up to matter little.
name: bench_throughput
description: mu(I) incline, Picard, eight slopes
base:
  rheology: {model: mu_i}
  geometry: {kind: inclined_plane, depth: 0.01}
  solver: {strategy: picard, cells: 100}
sweep:
  product:
    geometry.theta_deg: [22.0, 23.0, 24.0, 25.0, 26.0, 27.0, 28.0, 29.0]
