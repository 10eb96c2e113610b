# bad: the simulation section lacks the required key 't_end'.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
simulation: {dt_out: 0.001}
