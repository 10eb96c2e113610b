# expect: 'loss_table' speeds must increase strictly (1 after 2)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: lossy_gear, from: a, to: b, ratio: 2, loss_table: [[0, 1, 1, 0, 0], [2, 0.9, 0.9, 0.1, 0.1], [1, 0.8, 0.8, 0.1, 0.1]]}
simulation: {t_end: 1, dt_out: 0.1}
