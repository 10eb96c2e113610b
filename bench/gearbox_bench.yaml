# dtsim benchmark: the gearbox example (motor - input shaft - spline - gear
# mesh - output shaft - load), 1 s from rest, no load torque on `load`.
# Independent reference: bench/scipy_ref.py gearbox (same parameters).
model: gearbox_bench
inertias:
  motor: {J: 0.02}
  hub: {J: 5.0e-4}
  pinion: {J: 1.0e-3}
  gear: {J: 8.0e-3}
  load: {J: 0.5}
elements:
  input_shaft: {type: shaft, from: motor, to: hub, k: 1.5e+4, c: 0.3}
  sp1: {type: spline, from: hub, to: pinion, teeth: 24, k_tooth: 4.0e+5, c: 1.0, backlash: 2.0e-4,
        spacing_errors: {pattern: linear, alpha: 0.3}, G: exact}
  m1: {type: gear_mesh, from: pinion, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e+8, c: 2.0e+3,
       backlash: 0.0, teeth_from: 20, stiffness_variation: {amplitude: 0.0, phase: 0.0}}
  out_shaft: {type: shaft, from: gear, to: load, k: 4.0e+4, c: 1.0}
  drag: {type: damper, from: load, to: ground, c: 0.05}
  brg: {type: friction, from: gear, to: ground, torque: 0.5}
loads:
  - {on: motor, torque: {mean: 50.0, harmonics: [{freq: 60.0, amp: 30.0, phase: 0.0}]}}
sensors:
  motor_speed: {quantity: speed, of: motor}
  load_speed: {quantity: speed, of: load}
  shaft_torque: {quantity: torque, of: input_shaft}
simulation: {t_end: 1.0, dt_out: 2.0e-4, rtol: 1.0e-6, atol: 1.0e-9}
