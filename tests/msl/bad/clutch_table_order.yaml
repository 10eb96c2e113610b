# expect: 'mu_table' speeds must increase strictly (1 after 2)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, mu_table: [[0, 0.5], [2, 0.4], [1, 0.3]]}
simulation: {t_end: 1, dt_out: 0.1}
