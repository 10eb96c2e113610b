# expect: element 'g1' (ideal_gear): 'ratio' must be a finite non-zero number
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g1: {type: ideal_gear, from: a, to: b, ratio: 0}
simulation: {t_end: 1, dt_out: 0.1}
