# bad: differential d has a limited-slip clutch with the right output on ground.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  d: {type: differential, case: c, left: s, right: ground, lsd: {preload: 10}}
simulation: {t_end: 0.01, dt_out: 0.001}
