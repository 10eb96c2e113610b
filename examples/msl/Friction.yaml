# MSL Modelica.Mechanics.Rotational.Examples.Friction (MSL 4.x), written from
# /work/shared/reference/msl/examples.yaml:
#   torque -> inertia3 -> clutch -> inertia2 -> spring -> brake -> inertia1
# The brake's two flanges are one node, so the spring ends on inertia1 and the
# brake holds inertia1 against ground (MSL brake w = w of inertia1 = dtsim
# relative_speed, same sign).  Clutch and spring: from = flange_a, to = flange_b
# (MSL phi_rel = -relative_angle; clutch forward/backward swap).
# Drive torque: 200 sin(100 t) for t < 0.5, then 0, written as the sum of two
# sines: the second starts at t0 = 0.5 with phase 100*0.5 = 50 rad and cancels
# the first.
model: Friction
inertias:
  inertia3: {J: 1, speed: 100, angle: 0}
  inertia2: {J: 0.05, speed: 90, angle: 0}
  inertia1: {J: 1, speed: 90, angle: 0}
elements:
  clutch: {type: clutch, from: inertia3, to: inertia2, fn_max: 160, mu: 0.5, peak: 1, cgeo: 1}
  spring: {type: shaft, from: inertia2, to: inertia1, k: 160, c: 1}
  brake: {type: brake, from: inertia1, to: ground, fn_max: 1600, mu: 0.5, peak: 1, cgeo: 1,
          engage: {step: {t0: 0.5, height: 1}}}
loads:
  - on: inertia3
    torque:
      - {sine: {amp: 200, freq: 15.915494309189533}}                       # 50/pi Hz
      - {sine: {amp: -200, freq: 15.915494309189533, t0: 0.5, phase: 50}}
sensors:
  clutch_phi: {quantity: relative_angle, of: clutch}
  clutch_w: {quantity: relative_speed, of: clutch}
  inertia3_phi: {quantity: angle, of: inertia3}
  inertia3_w: {quantity: speed, of: inertia3}
  spring_phi: {quantity: relative_angle, of: spring}
  spring_w: {quantity: relative_speed, of: spring}
  brake_mode: {quantity: mode, of: brake}
  clutch_mode: {quantity: mode, of: clutch}
simulation: {t_end: 3.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
