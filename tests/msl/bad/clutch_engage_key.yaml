# expect: unknown key 'stop' in element 'c1' (clutch): 'engage' (did you mean 'step'?)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  c1: {type: clutch, from: a, to: b, fn_max: 10, engage: {stop: {t0: 1, height: 1}}}
simulation: {t_end: 1, dt_out: 0.1}
