# MSL Modelica.Mechanics.Rotational.Examples.OneWayClutchDisengaged (MSL 4.x),
# written from /work/shared/reference/msl/examples.yaml:
#   torque -> inertiaIn -> oneWayClutch -> inertiaOut <- constant load torque
# The clutch is never engaged (f_normalized = 0): only the free-wheel acts
# (it releases the lock at MSL's tau0_max_low = 1e-4*mu0*cgeo*fn_max).
# oneWayClutch: from = flange_a = inertiaIn, to = flange_b = inertiaOut
# (MSL phi_rel = -relative_angle).  Start: MSL w_rel = 0.5 (overrunning).
model: OneWayClutchDisengaged
inertias:
  inertiaIn: {J: 1, speed: -0.5, angle: 0}
  inertiaOut: {J: 1, speed: 0, angle: 0}
elements:
  oneWayClutch: {type: one_way_clutch, from: inertiaIn, to: inertiaOut, fn_max: 3, mu: 0.5,
                 peak: 25, cgeo: 1, engage: 0}
loads:
  - {on: inertiaIn, torque: {sine: {amp: 10, freq: 2, offset: 0.3}}}   # 0.3 + 10 sin(4 pi t)
  - {on: inertiaOut, torque: -0.3}
sensors:
  inertiaIn_phi: {quantity: angle, of: inertiaIn}
  inertiaIn_w: {quantity: speed, of: inertiaIn}
  owc_phi: {quantity: relative_angle, of: oneWayClutch}
  owc_w: {quantity: relative_speed, of: oneWayClutch}
  owc_mode: {quantity: mode, of: oneWayClutch}
  owc_torque: {quantity: torque, of: oneWayClutch}
simulation: {t_end: 2.0, dt_out: 0.0005, rtol: 1.0e-8, atol: 1.0e-10}
