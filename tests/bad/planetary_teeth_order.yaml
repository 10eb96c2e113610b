# bad: planetary pg has teeth_ring <= teeth_sun.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: s, ring: r, carrier: c, teeth_sun: 40, teeth_ring: 30}
simulation: {t_end: 0.01, dt_out: 0.001}
