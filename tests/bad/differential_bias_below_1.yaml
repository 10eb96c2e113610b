# bad: differential d has lsd bias_ratio 0.5 (T_high / T_low >= 1).
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  d: {type: differential, case: c, left: s, right: r, lsd: {preload: 10, bias_ratio: 0.5}}
simulation: {t_end: 0.01, dt_out: 0.001}
