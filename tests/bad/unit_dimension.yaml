# bad: shaft s1 has k: "3 mm", a length where a torsional stiffness [N.m/rad] is expected.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: "3 mm"}
simulation: {t_end: 0.01, dt_out: 0.001}
