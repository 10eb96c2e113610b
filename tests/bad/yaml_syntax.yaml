# bad: YAML syntax error -- the flow map of inertia 'b' on line 5 is closed
# with ']' instead of '}' (column 13).
inertias:
  a: {J: 1.0}
  b: {J: 2.0]
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
