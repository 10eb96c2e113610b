# bad: duplicate key 'k' in the map of shaft s1.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0, c: 0.1, k: 200.0}
simulation: {t_end: 0.01, dt_out: 0.001}
