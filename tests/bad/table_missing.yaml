# bad: the load table file no_such_table.csv does not exist.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
loads:
  - {on: b, torque: {table: no_such_table.csv, column: load_torque}}
simulation: {t_end: 0.01, dt_out: 0.001}
