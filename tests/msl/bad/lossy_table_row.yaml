# expect: 'loss_table' row 2 must be [w, eta_mf1, eta_mf2, tau_bf1, tau_bf2]
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2, loss_table: [[0, 0.5, 0.5, 0, 0], [1, 0.5, 0.5, 0]]}
simulation: {t_end: 1, dt_out: 0.1}
