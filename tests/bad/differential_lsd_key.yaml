# bad: differential d has an unknown key in lsd (prelaod).
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  d: {type: differential, case: c, left: s, right: r, lsd: {prelaod: 10}}
simulation: {t_end: 0.01, dt_out: 0.001}
