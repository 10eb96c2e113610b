# expect: 'peak' (break-away over sliding torque) must be >= 1, got 0.5
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, peak: 0.5}
simulation: {t_end: 1, dt_out: 0.1}
