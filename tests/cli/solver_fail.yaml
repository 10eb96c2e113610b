# solver failure: at t = 0.05 s a step torque of 1e300 N.m hits an inertia of
# 1e-10 kg.m2; the acceleration overflows and CVODE cannot continue.
inertias:
  a: {J: 1.0e-10}
  b: {J: 1.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0, c: 0.1}
loads:
  - {on: a, torque: {step: {t0: 0.05, height: 1.0e300}}}
sensors:
  wa: {quantity: speed, of: a}
  tq: {quantity: torque, of: s1}
simulation: {t_end: 0.1, dt_out: 0.001}
