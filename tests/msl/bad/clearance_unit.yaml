# expect: element 'cl' (clearance): 'b' has unit 'mm', which is not convertible to 'rad'
inertias:
  a: {J: 1}
  b: {J: 1}
elements:
  cl: {type: clearance, from: a, to: b, k: 1.0e4, b: "1 mm"}
simulation: {t_end: 1, dt_out: 0.1}
