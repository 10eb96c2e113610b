# expect: 'mu_table' row 2 must be a pair [w, mu]
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, mu_table: [[0, 0.5], [1]]}
simulation: {t_end: 1, dt_out: 0.1}
