# MSL Modelica.Mechanics.Rotational.Examples.Backlash (MSL 4.x), the compared
# part, written from /work/shared/reference/msl/examples.yaml: two independent
# 1-DOF oscillators released from phi = pi/2 at rest,
#   ground -> springDamper   -> inertia1  (linear spring-damper)
#   ground -> elastoBacklash -> inertia2  (ElastoBacklash, b = pi/4 total)
# (the third, ElastoBacklash2 on inertia3, is not compared and left out).
# MSL flange_a is on ground, flange_b on the inertia, so MSL phi_rel = theta of
# the inertia; here from = the inertia, to = ground: relative_angle = theta,
# the same sign.  phi_rel0 = 0; phi_nominal only scales MSL's states.
model: Backlash
inertias:
  inertia1: {J: 5, angle: 1.570796326794897, speed: 0}
  inertia2: {J: 5, angle: 1.570796326794897, speed: 0}
elements:
  springDamper: {type: shaft, from: inertia1, to: ground, k: 2.0e4, c: 50}
  elastoBacklash: {type: clearance, from: inertia2, to: ground, b: 0.7853981633974483,
                   k: 2.0e4, c: 50}
sensors:
  eb_phi: {quantity: relative_angle, of: elastoBacklash}
  eb_w: {quantity: relative_speed, of: elastoBacklash}
  sd_phi: {quantity: relative_angle, of: springDamper}
  sd_w: {quantity: relative_speed, of: springDamper}
  eb_torque: {quantity: torque, of: elastoBacklash}
simulation: {t_end: 1.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
