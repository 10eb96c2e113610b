# expect: the supported gear closes a loop of rigid elements
inertias:
  a: {J: 1}
  b: {J: 1}
  h: {J: 1}
elements:
  g0: {type: ideal_gear, from: a, to: b, ratio: 3}
  g: {type: ideal_gear, from: a, to: b, ratio: 3, support: h}
simulation: {t_end: 1, dt_out: 0.1}
