# bad: damper d1 has a negative damping c (c must be >= 0).
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
  d1: {type: damper, from: b, to: ground, c: -0.5}
simulation: {t_end: 0.01, dt_out: 0.001}
