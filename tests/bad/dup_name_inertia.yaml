# bad: duplicate name -- the element 'b' has the name of an inertia.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  b: {type: shaft, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
