# expect: missing required key 'loss_table'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2}
simulation: {t_end: 1, dt_out: 0.1}
