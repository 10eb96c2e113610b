# examples/embed: the model embed.c loads.  One inertia spun up by a constant
# torque against a viscous drag to ground: J dw/dt = T - c w, w(0) = 0, so
# w(t) = (T/c) (1 - exp(-c t / J)).  embed.c sets J to 0.03 kg.m2.
model: spin_up
inertias:
  motor: {J: 0.01}
elements:
  drag: {type: damper, from: motor, to: ground, c: 0.06}
loads:
  - {on: motor, torque: 1.2}
sensors:
  motor_speed: {quantity: speed, of: motor}
simulation: {t_end: 1.0, dt_out: 0.01, rtol: 1.0e-10, atol: 1.0e-12}
