# bad: planetary pg gives an r_ring that is not r_sun teeth_ring / teeth_sun.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: s, ring: r, carrier: c, teeth_sun: 30, teeth_ring: 90, planet_J: 1.0e-4,
       meshes: {k_sun: 1.0e8, k_ring: 1.0e8, r_sun: 0.03, r_ring: 0.1}}
simulation: {t_end: 0.01, dt_out: 0.001}
