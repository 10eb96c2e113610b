# expect: unknown key 'fnmax' in element 'c1' (clutch) (did you mean 'fn_max'?)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fnmax: 10}
simulation: {t_end: 1, dt_out: 0.1}
