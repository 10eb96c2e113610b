# bad: planetary pg has 3 planets but 2 planet_phases.
inertias:
  s: {J: 0.01}
  r: {J: 0.2}
  c: {J: 0.05}
elements:
  pg: {type: planetary, sun: s, ring: r, carrier: c, teeth_sun: 30, teeth_ring: 90, planets: 3, planet_phases: [0, 2.0]}
simulation: {t_end: 0.01, dt_out: 0.001}
