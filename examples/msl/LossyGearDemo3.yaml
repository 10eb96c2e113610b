# MSL Modelica.Mechanics.Rotational.Examples.LossyGearDemo3 (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   torque1 (0) -> Inertia1 -> gear (LossyGear, ratio 1) -> Inertia2 <- torque2
#   (step 1 N.m at 0.5 s); no supports (ground).  25 % efficiency and bearing
#   friction tau_bf1 = 0.625, tau_bf2 = 2.5: rolling forward from 10 rad/s, the
#   driving side is undecided (tau_eta = 0 exactly: both quadrants give the
#   same loss, 1 N.m); the gear decelerates and sticks at t = 0.02 s and the
#   step load cannot move it.
model: LossyGearDemo3
inertias:
  Inertia1: {J: 0.001}
  Inertia2: {J: 0.001, speed: 10, angle: 0}
elements:
  gear: {type: lossy_gear, from: Inertia1, to: Inertia2, ratio: 1,
         loss_table: [[0, 0.25, 0.25, 0.625, 2.5]]}
loads:
  - {on: Inertia2, torque: {step: {t0: 0.5, height: 1}}}
sensors:
  Inertia2_phi: {quantity: angle, of: Inertia2}
  Inertia2_w: {quantity: speed, of: Inertia2}
  gear_mode: {quantity: mode, of: gear}
  gear_torque: {quantity: torque, of: gear}
simulation: {t_end: 1.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 10, at: Inertia2}
