# bad: inertia 'a' has a negative J (J must be > 0).
inertias:
  a: {J: -1.5}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
