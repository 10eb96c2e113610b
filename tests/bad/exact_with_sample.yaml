# bad: spline sp1 asks for G: exact with only a sample of spacing errors
# (3 of 12 teeth measured); exact G needs every tooth, a sample needs G: approximate.
inertias:
  a: {J: 1.0}
  b: {J: 2.0}
elements:
  sp1:
    type: spline
    from: a
    to: b
    teeth: 12
    k_tooth: 4.0e5
    backlash: 1.0e-4
    G: exact
    spacing_errors:
      sample: [0.0, 2.0e-5, 5.0e-5]
simulation: {t_end: 0.01, dt_out: 0.001}
