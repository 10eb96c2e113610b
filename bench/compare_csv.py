#!/usr/bin/python3
"""Compare two trajectory CSVs (time,<sensor>,...) column by column.

usage: /usr/bin/python3 bench/compare_csv.py A.csv B.csv [--skip T]

For every sensor column present in both files (matched by name; if no names
match, by position), B is interpolated linearly onto A's times (within the
common time range, after t >= skip) and the difference is scaled by the
column's peak magnitude in B:
    rel = max_t |a(t) - b(t)| / max_t |b(t)|
(a pointwise |a-b|/|b| would blow up at zero crossings and at a chain end that
is still at rest).  Prints one line per column, `col=<name> max_abs=.. peak=..
rel=..`, then `max_rel=..` over all columns.  Exit status 1 if nothing could be
compared.
"""
import sys

import numpy as np


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        raise ValueError("%s: %d columns but %d names" % (path, data.shape[1], len(header)))
    return header, data


def compare(a_path, b_path, skip=0.0):
    ha, a = read_csv(a_path)
    hb, b = read_csv(b_path)
    ta, tb = a[:, 0], b[:, 0]
    pairs = [(n, ha.index(n), hb.index(n)) for n in ha[1:] if n in hb[1:]]
    if not pairs:   # fall back on position
        pairs = [("%s|%s" % (ha[i], hb[i]), i, i) for i in range(1, min(len(ha), len(hb)))]
    lo, hi = max(ta[0], tb[0], skip), min(ta[-1], tb[-1])
    sel = (ta >= lo - 1e-12) & (ta <= hi + 1e-12)
    res = []
    for name, ia, ib in pairs:
        va = a[sel, ia]
        vb = np.interp(ta[sel], tb, b[:, ib])
        diff = float(np.max(np.abs(va - vb))) if va.size else float("nan")
        peak = float(np.max(np.abs(b[:, ib]))) if b.shape[0] else float("nan")
        rel = diff / peak if peak > 0 else (0.0 if diff == 0 else float("inf"))
        res.append((name, diff, peak, rel))
    return res


def main(argv):
    if len(argv) not in (2, 4) or (len(argv) == 4 and argv[2] != "--skip"):
        print(__doc__, file=sys.stderr)
        return 2
    skip = float(argv[3]) if len(argv) == 4 else 0.0
    try:
        res = compare(argv[0], argv[1], skip)
    except (OSError, ValueError) as e:
        print("compare_csv: %s" % e, file=sys.stderr)
        return 1
    if not res:
        print("compare_csv: no common columns", file=sys.stderr)
        return 1
    for name, diff, peak, rel in res:
        print("col=%s max_abs=%.4g peak=%.4g rel=%.4g" % (name, diff, peak, rel))
    print("max_rel=%.4g" % max(r[3] for r in res))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
