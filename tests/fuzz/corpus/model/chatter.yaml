# A clutch whose engagement pulses with a period of 1e-14 s from t = 0.1 s:
# a switch every 5e-15 s.  dtsim must stop and report chattering (exit 3),
# keeping the rows computed so far, instead of crawling through 1e14 switches.
model: chatter
inertias: {a: {J: 1.0, speed: 1.0}, b: {J: 1.0}}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, engage: {pulse: {amp: 1, width: 50, period: 1.0e-14, t0: 0.1}}}
sensors:
  w: {quantity: speed, of: b}
simulation: {t_end: 1.0, dt_out: 0.01}
