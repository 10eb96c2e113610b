# bad: planetary pg has two members on ground (sun and ring: the carrier is held).
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: ground, ring: ground, carrier: c, teeth_sun: 30, teeth_ring: 90}
simulation: {t_end: 0.01, dt_out: 0.001}
