# expect: inertia 'out': its motion is fixed by a supported ideal_gear
inertias:
  a: {J: 1}
  out: {J: 0, speed: 3}
  housing: {J: 1}
  load: {J: 1}
elements:
  g: {type: ideal_gear, from: a, to: out, ratio: 3, support: housing}
  s: {type: shaft, from: out, to: load, k: 100}
simulation: {t_end: 1, dt_out: 0.1}
