# dtsim example: a two-stage drive train with a spline joint (Kahraman 2001).
#
#   motor --input_shaft-- hub ==sp1== pinion )m1( gear --out_shaft-- load
#                                                  |brg (Coulomb)     |drag
# Equations (SI; phi = theta_from - theta_to; +T on `to`, -T on `from`):
#   J_i theta_i'' = sum of element torques on i + loads on i
#   shaft:     T = k*phi + c*phi'
#   spline:    T = k_tooth*a*G(phi/a) + c*phi',  G exact (eq. 9b) with linear
#              spacing errors alpha_i = (i-1)*alpha (eq. 11)
#   gear_mesh: delta = r_from*theta_from - r_to*theta_to,
#              F = k*(1 + amp*cos(teeth_from*theta_from + phase))*gb(delta) + c*delta'
#              torque -r_from*F on pinion, +r_to*F on gear
#   damper:    T = c*phi' (to ground);  friction: Coulomb 0.5 N.m, stick/slip
#   motor torque: 50 + 30*cos(2*pi*60*t);  load torque: recorded table
model: two_stage_demo
inertias:
  motor:  {J: 0.02}
  hub:    {J: 5.0e-4}
  pinion: {J: 1.0e-3}
  gear:   {J: 8.0e-3}
  load:   {J: 0.5}
elements:
  input_shaft: {type: shaft, from: motor, to: hub, k: 1.5e4, c: 0.3}
  sp1:
    type: spline
    from: hub
    to: pinion
    teeth: 24
    k_tooth: 4.0e5
    c: 1.0
    backlash: 2.0e-4
    spacing_errors:
      pattern: linear
      alpha: 0.3
    G: exact
  m1: {type: gear_mesh, from: pinion, to: gear, r_from: 0.03, r_to: 0.09, k: 2.0e8, c: 2.0e3,
       backlash: 0.0, teeth_from: 20, stiffness_variation: {amplitude: 0.0, phase: 0.0}}
  out_shaft: {type: shaft, from: gear, to: load, k: 4.0e4, c: 1.0}
  drag: {type: damper, from: load, to: ground, c: 0.05}
  brg:  {type: friction, from: gear, to: ground, torque: 0.5}
loads:
  - {on: motor, torque: {mean: 50.0, harmonics: [{freq: 60.0, amp: 30.0, phase: 0.0}]}}
  - {on: load, torque: {table: recorded_input.csv, column: load_torque}}
sensors:
  motor_speed:  {quantity: speed, of: motor}
  load_speed:   {quantity: speed, of: load}
  shaft_torque: {quantity: torque, of: input_shaft}
  sp1_contact:  {quantity: teeth_in_contact, of: sp1}
simulation: {t_end: 2.0, dt_out: 2.0e-4, rtol: 1.0e-7, atol: 1.0e-9}
initial: {speed: 150.0}
