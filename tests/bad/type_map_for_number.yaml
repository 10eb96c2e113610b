# bad: wrong type -- shaft s1 has a map where the number 'k' is expected.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: {value: 100.0}}
simulation: {t_end: 0.01, dt_out: 0.001}
