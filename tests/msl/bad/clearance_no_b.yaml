# expect: element 'cl' (clearance): missing required key 'b' [rad]
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  cl: {type: clearance, from: a, to: b, k: 1.0e4}
simulation: {t_end: 1, dt_out: 0.1}
