# expect: unknown inertia 'housng' (did you mean 'housing'?)
inertias:
  a: {J: 1}
  b: {J: 1}
  housing: {J: 1}
elements:
  g: {type: ideal_gear, from: a, to: b, ratio: 3, support: housng}
simulation: {t_end: 1, dt_out: 0.1}
