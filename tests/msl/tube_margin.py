#!/usr/bin/env python3
"""Max deviation of a test result relative to the MSL tube, per signal.

usage: tube_margin.py TUBE_CHECK_PY REF.csv TEST.csv --signals SIGNALS.txt [--tol 2e-3]

For every test sample inside the reference time range (widened by the tube
half-width X), d = how far it lies outside the band [min, max] of the
reference over [t - X, t + X]; the tube allows d <= Y (the tube half-height).
The relative deviation is max(d / Y): <= 1 inside the tube (0: within the
reference's own band), > 1 outside.  The band and X, Y are computed by the
functions of tube_check.py itself (imported from TUBE_CHECK_PY), so this is
the same criterion.  Prints one line per signal, then
`max_rel_dev <value> <signal>`.  Exit 0 always (tube_check.py decides).
"""
import importlib.util
import sys


def load_tube_check(path):
    spec = importlib.util.spec_from_file_location("tube_check", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def margin(tc, t_ref, y_ref, t_test, y_test, tol):
    t0, t1 = t_ref[0], t_ref[-1]
    span = t1 - t0
    X = tol * (span + abs(t0))
    ymax, ymin = max(y_ref), min(y_ref)
    R = max(0.0004, ((ymax - ymin) + abs(ymin)) / span) if span > 0 else 0.0
    Y = X * R
    worst, worst_t = 0.0, None
    for t, y in zip(t_test, y_test):
        if t < t0 - X or t > t1 + X:
            continue
        hi, lo = tc.window_extrema(t_ref, y_ref, t - X, t + X)
        d = max(y - hi, lo - y, 0.0)
        r = d / Y if Y > 0 else (0.0 if d == 0 else float("inf"))
        if r > worst:
            worst, worst_t = r, t
    return worst, worst_t


def main(argv):
    args = argv[1:]
    tol = 2e-3
    sig_file = None
    if "--tol" in args:
        k = args.index("--tol"); tol = float(args[k + 1]); del args[k:k + 2]
    if "--signals" in args:
        k = args.index("--signals"); sig_file = args[k + 1]; del args[k:k + 2]
    if len(args) != 3:
        sys.exit(__doc__)
    tc = load_tube_check(args[0])
    _, ref = tc.read_csv(args[1])
    _, test = tc.read_csv(args[2])
    if sig_file:
        with open(sig_file) as f:
            sigs = [s.strip() for s in f if s.strip()]
    else:
        sigs = list(ref)
    sigs = [s for s in sigs if s != "time"]
    overall, osig = 0.0, "-"
    for s in sigs:
        if s not in ref or s not in test:
            print(f"{s}: missing ({'reference' if s not in ref else 'test'})")
            overall, osig = float("inf"), s
            continue
        r, t = margin(tc, ref["time"], ref[s], test["time"], test[s], tol)
        where = f" at t={t:.6g}" if t is not None else ""
        print(f"{s}: rel_dev {r:.3g}{where}")
        if r > overall or osig == "-":
            overall, osig = r, s
    print(f"max_rel_dev {overall:.3g} {osig}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
