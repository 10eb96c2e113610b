# expect: element 'c1' (clutch): missing required key 'fn_max' [N]
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b}
simulation: {t_end: 1, dt_out: 0.1}
