# MSL Modelica.Mechanics.Rotational.Examples.OneWayClutch (MSL 4.x), written
# from /work/shared/reference/msl/examples.yaml:
#   torque -> inertiaIn -> oneWayClutch -> inertiaOut (free end)
# oneWayClutch: from = flange_a = inertiaIn, to = flange_b = inertiaOut; it
# locks when inertiaIn would overtake inertiaOut (MSL w_rel < 0).  MSL phi_rel
# = -relative_angle.  Start: MSL w_rel = 0.5 > 0 (overrunning, startForward
# false, not stuck) = dtsim mode -1.
# f_normalized: pulse of 1 during the first 50 % of each 1.3 s period from 0.3 s.
model: OneWayClutch
inertias:
  inertiaIn: {J: 1, speed: -0.5, angle: 0}
  inertiaOut: {J: 1, speed: 0, angle: 0}
elements:
  oneWayClutch: {type: one_way_clutch, from: inertiaIn, to: inertiaOut, fn_max: 3, mu: 0.5,
                 peak: 25, cgeo: 1, engage: {pulse: {amp: 1, width: 50, period: 1.3, t0: 0.3}}}
loads:
  - {on: inertiaIn, torque: {sine: {amp: 10, freq: 3}}}   # 10 sin(6 pi t)
sensors:
  inertiaIn_phi: {quantity: angle, of: inertiaIn}
  inertiaIn_w: {quantity: speed, of: inertiaIn}
  owc_phi: {quantity: relative_angle, of: oneWayClutch}
  owc_w: {quantity: relative_speed, of: oneWayClutch}
  owc_mode: {quantity: mode, of: oneWayClutch}
  owc_torque: {quantity: torque, of: oneWayClutch}
simulation: {t_end: 2.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
