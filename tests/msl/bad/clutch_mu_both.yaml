# expect: give either 'mu' or 'mu_table', not both
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, mu: 0.5, mu_table: [[0, 0.5]]}
simulation: {t_end: 1, dt_out: 0.1}
