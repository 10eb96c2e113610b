# expect: 'loss_table' row 1: tau_bf2 must be >= 0 N.m, got -0.5
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2, loss_table: [[0, 0.9, 0.9, 0.5, -0.5]]}
simulation: {t_end: 1, dt_out: 0.1}
