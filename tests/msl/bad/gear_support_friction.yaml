# expect: friction, clutch and lossy-gear elements on such an inertia are not supported
inertias:
  a: {J: 1}
  b: {J: 1}
  h: {J: 1}
elements:
  g: {type: ideal_gear, from: a, to: b, ratio: 3, support: h}
  fa: {type: friction, from: a, to: ground, torque: 1}
  fb: {type: friction, from: b, to: ground, torque: 1}
  fh: {type: friction, from: h, to: ground, torque: 1}
simulation: {t_end: 1, dt_out: 0.1}
