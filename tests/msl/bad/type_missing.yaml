# expect: missing required key 'type' (one of: shaft, damper, spline, gear_mesh, friction, clutch, brake, one_way_clutch, ideal_gear, clearance, lossy_gear, planet_mesh, planetary, limited_slip, differential)
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  x: {from: a, to: b}
simulation: {t_end: 1, dt_out: 0.1}
