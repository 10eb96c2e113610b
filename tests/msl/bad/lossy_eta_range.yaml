# expect: 'loss_table' row 1: eta_mf2 must be in (0, 1], got 1.2
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2, loss_table: [[0, 0.9, 1.2, 0, 0]]}
simulation: {t_end: 1, dt_out: 0.1}
