# bad: spline sp1 lacks the required key 'k_tooth'.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  sp1: {type: spline, from: a, to: b, teeth: 12, backlash: 1.0e-4}
simulation: {t_end: 0.01, dt_out: 0.001}
