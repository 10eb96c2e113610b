# bad: differential d has ratio 0.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  d: {type: differential, case: c, left: s, right: r, ratio: 0}
simulation: {t_end: 0.01, dt_out: 0.001}
