# bad: planet_mesh pm1 has mesh: sideways (external or internal).
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pm1: {type: planet_mesh, from: s, to: r, carrier: c, mesh: sideways, r_from: 0.03, r_to: 0.03, k: 1.0e8}
simulation: {t_end: 0.01, dt_out: 0.001}
