# expect: element 'g1' (ideal_gear): 'to: ground' is not allowed for this element type
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g1: {type: ideal_gear, from: a, to: ground, ratio: 3}
simulation: {t_end: 1, dt_out: 0.1}
