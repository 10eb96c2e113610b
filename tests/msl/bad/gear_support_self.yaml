# expect: 'support' must be a third inertia (the housing), not 'from' or 'to'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  g: {type: ideal_gear, from: a, to: b, ratio: 3, support: a}
simulation: {t_end: 1, dt_out: 0.1}
