# bad: the load table table_short_row.csv has a row (line 5) with a missing column.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
loads:
  - {on: b, torque: {table: table_short_row.csv, column: load_torque}}
simulation: {t_end: 0.01, dt_out: 0.001}
