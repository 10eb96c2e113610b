# bad: unknown element type 'shaf' for s1 (did you mean 'shaft'?).
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaf, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
