# expect: unknown key 'support'
inertias:
  a: {J: 1}
  b: {J: 1}
  h: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2, support: h, loss_table: [[0, 0.5, 0.5, 0, 0]]}
simulation: {t_end: 1, dt_out: 0.1}
