# bad: planetary pg has no carrier.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: s, ring: r, teeth_sun: 30, teeth_ring: 90}
simulation: {t_end: 0.01, dt_out: 0.001}
