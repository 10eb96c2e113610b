# MSL Modelica.Mechanics.Rotational.Examples.FirstGrounded (MSL 4.x), written from
# /work/shared/reference/msl/examples.yaml:
#   torque -> inertia1 -> idealGear -> inertia2 -> spring -> inertia3,
#   damper between inertia2.flange_b and ground.
# Identical physics to First: the torque source and the gear have no support
# flange (useSupport = false, implicitly grounded); the reference CSV is
# byte-identical to First.csv.
# idealGear: phi(flange_a) = 10 phi(flange_b) = ideal_gear ratio 10 (rigid: the
# motor inertia 0.1 kg.m2 and inertia2 are one body).  Spring and damper: from =
# flange_a, to = flange_b / ground, so MSL phi_rel = -relative_angle.
model: FirstGrounded
inertias:
  inertia1: {J: 0.1}
  inertia2: {J: 2, speed: 0, angle: 0}
  inertia3: {J: 2, speed: 0}
elements:
  idealGear: {type: ideal_gear, from: inertia1, to: inertia2, ratio: 10}
  spring: {type: shaft, from: inertia2, to: inertia3, k: 1.0e4}
  damper: {type: damper, from: inertia2, to: ground, c: 10}
loads:
  - {on: inertia1, torque: {sine: {amp: 10, freq: 5}}}   # 10 sin(10 pi t)
sensors:
  damper_phi: {quantity: relative_angle, of: damper}
  damper_w: {quantity: relative_speed, of: damper}
  inertia3_phi: {quantity: angle, of: inertia3}
  inertia3_w: {quantity: speed, of: inertia3}
  gear_torque: {quantity: torque, of: idealGear}
simulation: {t_end: 1.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
