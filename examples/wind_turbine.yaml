# dtsim example: a 2 MW wind-turbine drive train.
#
#   rotor --main_shaft-- carrier [pg1: planetary, ring on ground] sun --sun_shaft-- wheel1
#     )m2( pinion2 --int_shaft-- wheel3 )m3( pinion3 ==coupling (spline)== generator
#
# Stage 1: planetary, 3 planets, teeth 21 / 99 (planets 39): carrier in, sun out,
#   w_sun / w_carrier = 1 + 99/21 = 5.714; compliant meshes (sun-planet and
#   ring-planet along their lines of action in the carrier's frame) with backlash and
#   mesh stiffness variation at the planetary mesh frequency z_r (w_r - w_c).
# Stage 2 and 3: parallel helical stages as gear meshes, 100:28 and 92:24 teeth
#   (3.571 and 3.833): overall 78.2, rotor 15.2 rpm -> generator 1190 rpm.
# Generator coupling: a 30-tooth spline with clearance (exact G) between the
#   high-speed pinion and the generator rotor.
# Loads: aerodynamic torque on the rotor with the blade-passing (3P) harmonic;
#   the generator's torque-speed slope as a damper to ground (c = T_rated / w_rated).
model: wind_turbine_2MW
inertias:
  rotor:     {J: 4.0e6}
  carrier:   {J: 900}
  sun:       {J: 3.0}
  wheel1:    {J: 40}
  pinion2:   {J: 0.6}
  wheel3:    {J: 6.0}
  pinion3:   {J: 0.08}
  hub:       {J: 0.2}
  generator: {J: 90}
elements:
  main_shaft: {type: shaft, from: rotor, to: carrier, k: 1.2e8, c: 4.0e5}
  pg1:
    type: planetary
    sun: sun
    ring: ground
    carrier: carrier
    teeth_sun: 21
    teeth_ring: 99
    planets: 3
    planet_J: 8.0
    planet_mass: 450
    orbit_radius: 0.6
    meshes:
      k_sun: 6.0e9
      k_ring: 9.0e9
      c_sun: 2.0e4
      c_ring: 3.0e4
      r_sun: 0.21
      backlash_sun: 1.0e-4
      backlash_ring: 1.0e-4
      stiffness_variation_sun: {amplitude: 0.05, phase: 0.0}
      stiffness_variation_ring: {amplitude: 0.05, phase: 0.3}
  sun_shaft: {type: shaft, from: sun, to: wheel1, k: 3.0e7, c: 500}
  m2: {type: gear_mesh, from: wheel1, to: pinion2, r_from: 0.5, r_to: 0.14, k: 4.0e9, c: 1.0e4,
       backlash: 5.0e-5, teeth_from: 100, stiffness_variation: {amplitude: 0.04, phase: 0.0}}
  int_shaft: {type: shaft, from: pinion2, to: wheel3, k: 6.0e6, c: 100}
  m3: {type: gear_mesh, from: wheel3, to: pinion3, r_from: 0.23, r_to: 0.06, k: 2.0e9, c: 3.0e3,
       backlash: 3.0e-5, teeth_from: 92, stiffness_variation: {amplitude: 0.04, phase: 0.0}}
  hs_shaft: {type: shaft, from: pinion3, to: hub, k: 8.0e5, c: 20}
  coupling: {type: spline, from: hub, to: generator, teeth: 30, k_tooth: 2.0e5, c: 10,
             backlash: 2.0e-4, G: exact}
  gen_torque: {type: damper, from: generator, to: ground, c: 130}
loads:
  - {on: rotor, torque: {mean: 1.25e6, harmonics: [{freq: 0.76, amp: 6.0e4, phase: 0.0}]}}
sensors:
  rotor_speed: {quantity: speed, of: rotor}
  generator_speed: {quantity: speed, of: generator}
  main_shaft_torque: {quantity: torque, of: main_shaft}
  ring_torque: {quantity: torque, of: pg1}
  sun_mesh_force: {quantity: mesh_force, of: pg1.sun.1}
  ring_mesh_force: {quantity: mesh_force, of: pg1.ring.1}
  sun_mesh_contact: {quantity: teeth_in_contact, of: pg1.sun.1}
  coupling_torque: {quantity: torque, of: coupling}
  coupling_teeth: {quantity: teeth_in_contact, of: coupling}
simulation: {t_end: 1.0, dt_out: 1.0e-3, rtol: 1.0e-7, atol: 1.0e-9}
initial: {speed: 1.59}
