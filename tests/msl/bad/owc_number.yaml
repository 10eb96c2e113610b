# expect: element 'o1' (one_way_clutch): 'peak' must be a number, got 'high'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  o1: {type: one_way_clutch, from: a, to: b, peak: high}
simulation: {t_end: 1, dt_out: 0.1}
