# bad: spline sp1 has teeth: 100001 (teeth must be <= 100000).
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  sp1: {type: spline, from: a, to: b, teeth: 100001, k_tooth: 4.0e5, G: linear}
simulation: {t_end: 0.01, dt_out: 0.001}
