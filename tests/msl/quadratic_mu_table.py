#!/usr/bin/env python3
"""Print the mu_table that examples/msl/SimpleGearShift.yaml uses for MSL's
QuadraticSpeedDependentTorque: tau = tau_nominal*(w/w_nominal)^2 braking the
load, as a dtsim brake with fn_max = 1, cgeo = 1 and mu(|w|) = |tau(w)|.

usage: quadratic_mu_table.py [TAU_NOMINAL W_NOMINAL W_MAX STEP]
(default 20 10.471975511966 10 0.05).  Linear interpolation of w^2 on a grid
of step h overestimates by at most (tau/w_nominal^2)*h^2/4 (1.1e-4 N.m here).
"""
import sys

tau, wn, wmax, h = 20.0, 10.471975511966, 10.0, 0.05
if len(sys.argv) == 5:
    tau, wn, wmax, h = map(float, sys.argv[1:])
n = int(round(wmax / h))
rows = [f"[{k * h:.2f}, {tau * (k * h / wn) ** 2:.12g}]" for k in range(n + 1)]
out, line = [], "    mu_table: ["
for i, r in enumerate(rows):
    piece = r + (", " if i < len(rows) - 1 else "]")
    if len(line) + len(piece) > 98:
        out.append(line.rstrip())
        line = "      "
    line += piece
out.append(line)
print("\n".join(out))
