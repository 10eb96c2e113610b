# bad: shaft s1 has a negative stiffness k (k must be >= 0).
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: -100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
