# MSL Modelica.Mechanics.Rotational.Examples.LossyGearDemo1 (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   torque1 -> Inertia1 -> gear (LossyGear) -> Inertia2 <- torque2; supports on
#   ground.  50 % mesh efficiency either way, no bearing friction: the gear
#   sticks whenever neither side can drive the other through the losses.
# The gear's w_a is the speed of Inertia1 (`from`), so its mode has MSL's sign.
model: LossyGearDemo1
inertias:
  Inertia1: {J: 1}
  Inertia2: {J: 1.5, speed: 0, angle: 0}
elements:
  gear: {type: lossy_gear, from: Inertia1, to: Inertia2, ratio: 2,
         loss_table: [[0, 0.5, 0.5, 0, 0]]}
loads:
  - {on: Inertia1, torque: {sine: {amp: 10, freq: 1}}}
  - {on: Inertia2, torque: {ramp: {height: 5, duration: 2, offset: -10}}}
sensors:
  Inertia2_phi: {quantity: angle, of: Inertia2}
  Inertia2_w: {quantity: speed, of: Inertia2}
  gear_mode: {quantity: mode, of: gear}
  gear_torque: {quantity: torque, of: gear}
simulation: {t_end: 0.5, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
initial: {speed: 0, at: Inertia2}
