# MSL Modelica.Mechanics.Rotational.Examples.LossyGearDemo2 (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   torque1 -> bearingFriction -> Inertia1 -> gear (LossyGear) -> Inertia2 <-
#   torque2; supports on ground.
# BearingFriction (tau_pos = [0, 0.5; 1, 1], peak 1) is exactly a brake on
# Inertia1 with fn_max 1, cgeo 1 and mu_table = tau_pos (sliding torque
# tau_pos(|w|), linear extrapolation beyond 1 rad/s, stuck while
# |T| <= peak tau_pos(0)); its w is that of Inertia1 (mode with MSL's sign).
model: LossyGearDemo2
inertias:
  Inertia1: {J: 1}
  Inertia2: {J: 1.5, speed: 0, angle: 0}
elements:
  bearingFriction: {type: brake, from: Inertia1, to: ground, fn_max: 1, cgeo: 1, peak: 1,
                    mu_table: [[0, 0.5], [1, 1]]}
  gear: {type: lossy_gear, from: Inertia1, to: Inertia2, ratio: 2,
         loss_table: [[0, 0.5, 0.5, 0, 0]]}
loads:
  - {on: Inertia1, torque: {sine: {amp: 10, freq: 1}}}
  - {on: Inertia2, torque: {ramp: {height: 5, duration: 2, offset: -10}}}
sensors:
  Inertia2_phi: {quantity: angle, of: Inertia2}
  Inertia2_w: {quantity: speed, of: Inertia2}
  bf_mode: {quantity: mode, of: bearingFriction}
  gear_mode: {quantity: mode, of: gear}
  gear_torque: {quantity: torque, of: gear}
  bf_torque: {quantity: torque, of: bearingFriction}
simulation: {t_end: 0.5, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 0, at: Inertia2}
