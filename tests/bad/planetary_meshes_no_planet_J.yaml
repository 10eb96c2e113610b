# bad: a compliant planetary (meshes) without planet_J.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: s, ring: r, carrier: c, teeth_sun: 30, teeth_ring: 90, meshes: {k_sun: 1.0e8, k_ring: 1.0e8, r_sun: 0.03}}
simulation: {t_end: 0.01, dt_out: 0.001}
