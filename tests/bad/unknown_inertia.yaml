# bad: shaft s1 connects to 'motr', which is not an inertia (did you mean 'motor'?).
inertias:
  motor: {J: 1.0}
  load: {J: 2.0}
elements:
  s1: {type: shaft, from: motr, to: load, k: 100.0}
simulation: {t_end: 0.01, dt_out: 0.001}
