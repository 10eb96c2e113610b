# bad: wrong type -- inertia 'b' has J: heavy, a string that is not a number.
inertias:
  a: {J: 1.0}
  b: {J: heavy}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
