# expect: a brake acts from one inertia to ground, so 'to' must be 'ground'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  br: {type: brake, from: a, to: b, fn_max: 10}
simulation: {t_end: 1, dt_out: 0.1}
