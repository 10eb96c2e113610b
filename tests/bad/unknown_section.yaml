# bad: unknown top-level section 'sensor' (should be 'sensors').
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
sensor:
  w: {quantity: speed, of: a}
simulation: {t_end: 0.01, dt_out: 0.001}
