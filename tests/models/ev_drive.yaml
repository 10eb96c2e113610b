# dtsim test model: an EV drive unit as the new user of issue 11 wrote it.
#
#   rotor =sp_rotor= in_shaft )m1( counter )m2( ring -disconnect- diff
#   diff -hs_l- wheel_l ~tyre_l~ vehicle,  diff -hs_r- wheel_r ~tyre_r~ vehicle
#   rotor ~rotor_drag~ ground,  vehicle ~road_drag~ ground
# Equations (SI; phi = theta_from - theta_to; +T on `to`, -T on `from`):
#   spline (26 teeth, measured spacing errors), gear meshes with backlash and
#   stiffness variation, an engaged clutch (locked), shafts T = k phi + c phi',
#   tyres as dampers T = c (w_wheel - w_vehicle), road drag T = c w_vehicle;
#   loads: drive 150 N.m on the rotor, grade -300 N.m on the vehicle.
# In steady rotation the tyres slip: w_wheel - w_vehicle = T_tyre / c_tyre.
model: ev_drive_unit
inertias:
  rotor:    {J: 0.04}
  in_shaft: {J: 0.002}
  counter:  {J: 0.01}
  ring:     {J: 0.15}
  diff:     {J: 0.05}
  wheel_l:  {J: 1.2}
  wheel_r:  {J: 1.2}
  vehicle:  {J: 154.0}
elements:
  sp_rotor:
    type: spline
    from: rotor
    to: in_shaft
    teeth: 26
    k_tooth: 2.0e6
    c: 2.0
    backlash: 5.0e-5
    spacing_errors: {values: [0, 1.1e-6, 3.0e-6, 2.2e-6, 4.1e-6, 5.0e-6, 3.3e-6, 6.2e-6, 7.0e-6, 5.5e-6,
                              8.1e-6, 9.0e-6, 7.7e-6, 1.02e-5, 1.1e-5, 9.4e-6, 1.21e-5, 1.3e-5, 1.15e-5,
                              1.42e-5, 1.5e-5, 1.33e-5, 1.61e-5, 1.7e-5, 1.55e-5, 1.83e-5]}
  m1: {type: gear_mesh, from: in_shaft, to: counter, r_from: 0.025, r_to: 0.075, k: 4.0e8, c: 1.0e3,
       backlash: 3.0e-5, teeth_from: 21, stiffness_variation: {amplitude: 0.1, phase: 0.0}}
  m2: {type: gear_mesh, from: counter, to: ring, r_from: 0.03, r_to: 0.09, k: 6.0e8, c: 1.5e3,
       backlash: 4.0e-5, teeth_from: 17, stiffness_variation: {amplitude: 0.08, phase: 0.3}}
  disconnect: {type: clutch, from: ring, to: diff, fn_max: 2.0e5, mu: 0.12, cgeo: 0.1}
  hs_l: {type: shaft, from: diff, to: wheel_l, k: 1.2e4, c: 5.0}
  hs_r: {type: shaft, from: diff, to: wheel_r, k: 1.2e4, c: 5.0}
  tyre_l: {type: damper, from: wheel_l, to: vehicle, c: 2000.0}
  tyre_r: {type: damper, from: wheel_r, to: vehicle, c: 2000.0}
  rotor_drag: {type: damper, from: rotor, to: ground, c: 0.01}
  road_drag: {type: damper, from: vehicle, to: ground, c: 20.0}
loads:
  - {on: rotor, torque: 150.0}
  - {on: vehicle, torque: -300.0}
sensors:
  rotor_speed: {quantity: speed, of: rotor}
  vehicle_speed: {quantity: speed, of: vehicle}
  clutch_torque: {quantity: torque, of: disconnect}
  m2_torque: {quantity: torque, of: m2}
  hs_l_torque: {quantity: torque, of: hs_l}
simulation: {t_end: 0.5, dt_out: 1.0e-4, rtol: 1.0e-7, atol: 1.0e-9}
initial: {speed: 470.0, at: rotor}
