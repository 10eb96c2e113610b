# MSL Modelica.Mechanics.Rotational.Examples.ElasticBearing (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   torque -> shaft -> idealGear -> spring -> load; idealGear.support ->
#   housing -> (ideal multiSensor) -> springDamper -> ground.
# The gear's housing is an inertia (`support: housing`): theta_shaft -
# theta_housing = 3 (theta_gear_out - theta_housing).  gear_out is the gear's
# output flange, where the spring starts: a massless node (J: 0) whose angle
# the gear fixes from the shaft and the housing.  springDamper: flange_a on
# ground, flange_b on the housing, so MSL phi_rel = housing angle = the
# relative_angle of a shaft element from housing to ground (same sign).
model: ElasticBearing
inertias:
  shaft: {J: 1, speed: 0, angle: 0}
  gear_out: {J: 0}
  load: {J: 50, speed: 0}
  housing: {J: 5, speed: 0, angle: 0}
elements:
  idealGear: {type: ideal_gear, from: shaft, to: gear_out, support: housing, ratio: 3}
  spring: {type: shaft, from: gear_out, to: load, k: 1000}
  springDamper: {type: shaft, from: housing, to: ground, k: 1.0e5, c: 5}
loads:
  - {on: shaft, torque: {ramp: {height: 100, duration: 5}}}
sensors:
  load_phi: {quantity: angle, of: load}
  load_w: {quantity: speed, of: load}
  shaft_phi: {quantity: angle, of: shaft}
  shaft_w: {quantity: speed, of: shaft}
  sd_phi: {quantity: relative_angle, of: springDamper}
  sd_w: {quantity: relative_speed, of: springDamper}
  gear_torque: {quantity: torque, of: idealGear}
  spring_torque: {quantity: torque, of: spring}
simulation: {t_end: 10, dt_out: 0.005, rtol: 1.0e-8, atol: 1.0e-10}
