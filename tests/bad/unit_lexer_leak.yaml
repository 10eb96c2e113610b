# bad unit: 'count^5.0e(-5' is malformed; udunits2's lexer leaks 2 bytes on it
# (suppressed with a reason in tests/lsan.supp), dtsim reports the unit.
inertias: {a: {J: 1 count^5.0e(-5}}
simulation: {t_end: 0.1, dt_out: 0.1}
