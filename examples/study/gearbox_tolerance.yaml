# examples/study: what manufacturing tolerances do to the example gearbox
# (examples/gearbox.yaml).  Two shaft stiffnesses vary within their
# tolerances and the spline sp1 gets random per-tooth spacing errors,
# redrawn for every sample (sigma 1e-4 rad, half the backlash); the
# metrics are the peak shaft torque and the mean teeth in contact in the
# second half of a 1 s run.  Sobol sequence in Saltelli's scheme: 32 base
# samples x (3 factors + 2) = 160 simulations, Sobol indices with bootstrap
# intervals.
#   dtsim study examples/gearbox.yaml examples/study/gearbox_tolerance.yaml -j 2 \
#         -o tolerance.csv --json tolerance.json --plot tolerance_plots
samples: 32
seed: 2026
sampling: sobol
sensitivity: {sobol: true, bootstrap: 200}
set: {simulation.t_end: 1.0}
parameters:
  input_shaft.k: {dist: normal, mean: 1.5e4, sd: 750}
  out_shaft.k: {dist: truncated_normal, mean: 4.0e4, sd: 2.0e3, lo: 3.6e4, hi: 4.4e4}
spacing_errors:
  sp1: {pattern: random, sigma: 1.0e-4}
metrics:
  peak_shaft_torque: {signal: shaft_torque, stat: abs_max, window: [0.5, 1.0], below: 160 N.m}
  sp1_mean_teeth: {signal: sp1_contact, stat: mean, window: [0.5, 1.0]}
