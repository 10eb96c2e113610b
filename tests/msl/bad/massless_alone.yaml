# expect: inertia 'node': 'J' must be > 0 kg.m2, got 0 (J = 0 is allowed only for a massless node
inertias:
  a: {J: 1}
  node: {J: 0}
elements:
  s: {type: shaft, from: a, to: node, k: 100}
simulation: {t_end: 1, dt_out: 0.1}
