# good: a correct model (used for --set, CLI option and unit checks): the
# initial speed is given in rpm, 1500 rpm = 157.0796327 rad/s.
inertias:
  motor: {J: 1.0}
  load: {J: 2.0}
elements:
  s1: {type: shaft, from: motor, to: load, k: 100.0, c: 0.1}
sensors:
  motor_speed: {quantity: speed, of: motor}
simulation: {t_end: 0.01, dt_out: 0.001}
initial: {speed: "1500 rpm"}
