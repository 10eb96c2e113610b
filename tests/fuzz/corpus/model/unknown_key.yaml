# bad: unknown key 'k_toth' in spline sp1 (a typo of 'k_tooth').
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  sp1:
    type: spline
    from: a
    to: b
    teeth: 12
    k_toth: 4.0e5
    backlash: 1.0e-4
sensors:
  w: {quantity: speed, of: a}
simulation: {t_end: 0.01, dt_out: 0.001}
