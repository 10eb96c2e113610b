# expect: element 'g1' (ideal_gear): missing required key 'ratio'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g1: {type: ideal_gear, from: a, to: b}
simulation: {t_end: 1, dt_out: 0.1}
