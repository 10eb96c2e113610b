# expect: 'ratio' must be a finite non-zero number
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 0, loss_table: [[0, 0.5, 0.5, 0, 0]]}
simulation: {t_end: 1, dt_out: 0.1}
