# bad: duplicate key -- two inertias are both named 'a' (line 3 and line 5).
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
  a: {J: 3.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
