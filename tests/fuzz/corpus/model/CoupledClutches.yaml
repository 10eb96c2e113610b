# MSL Modelica.Mechanics.Rotational.Examples.CoupledClutches (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   ground(support) | torque -> J1 -> clutch1 -> J2 -> clutch2 -> J3 -> clutch3 -> J4
# Each MSL clutch's flange_a is the dtsim `from`, flange_b the `to`, so MSL
# phi_rel = -relative_angle, w_rel = -relative_speed, and the modes +1/-1 swap
# (tests/msl/CoupledClutches.map).  Sliding torque 10*f N.m, break-away 11*f N.m.
model: CoupledClutches
inertias:
  J1: {J: 1, speed: 10, angle: 0}
  J2: {J: 1}
  J3: {J: 1}
  J4: {J: 1}
elements:
  clutch1:
    type: clutch
    from: J1
    to: J2
    fn_max: 20
    mu: 0.5
    peak: 1.1
    cgeo: 1
    engage: {sine: {amp: 1, freq: 0.2, phase: 1.5707963267948966}}   # cos(0.4 pi t)
  clutch2: {type: clutch, from: J2, to: J3, fn_max: 20, mu: 0.5, peak: 1.1, cgeo: 1,
            engage: {step: {t0: 0.4, height: 1}}}
  clutch3: {type: clutch, from: J3, to: J4, fn_max: 20, mu: 0.5, peak: 1.1, cgeo: 1,
            engage: {step: {t0: 0.9, height: 1}}}
loads:
  - {on: J1, torque: {sine: {amp: 10, freq: 5}}}   # 10 sin(10 pi t)
sensors:
  J1_phi: {quantity: angle, of: J1}
  J1_w: {quantity: speed, of: J1}
  clutch1_phi: {quantity: relative_angle, of: clutch1}
  clutch1_w: {quantity: relative_speed, of: clutch1}
  clutch2_phi: {quantity: relative_angle, of: clutch2}
  clutch2_w: {quantity: relative_speed, of: clutch2}
  clutch3_phi: {quantity: relative_angle, of: clutch3}
  clutch3_w: {quantity: relative_speed, of: clutch3}
  clutch1_mode: {quantity: mode, of: clutch1}
  clutch2_mode: {quantity: mode, of: clutch2}
  clutch3_mode: {quantity: mode, of: clutch3}
  clutch1_torque: {quantity: torque, of: clutch1}
simulation: {t_end: 1.5, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
