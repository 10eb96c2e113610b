# bad: the load table table_ok.csv has no column 'brake_torque'.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  s1: {type: shaft, from: a, to: b, k: 100.0}
loads:
  - {on: b, torque: {table: table_ok.csv, column: brake_torque}}
simulation: {t_end: 0.01, dt_out: 0.001}
