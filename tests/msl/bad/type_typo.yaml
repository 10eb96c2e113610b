# expect: unknown type 'clucth' (did you mean 'clutch'?)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  x: {type: clucth, from: a, to: b}
simulation: {t_end: 1, dt_out: 0.1}
