#!/usr/bin/env python3
"""Map a dtsim result CSV onto MSL signal names (for tube_check.py).

usage: map_columns.py DTSIM.csv MAP_FILE OUT.csv

MAP_FILE lines (after '#' comments): DTSIM_COLUMN MSL_SIGNAL FACTOR
  FACTOR  a number: msl = FACTOR * dtsim.  dtsim's relative angle and speed
          are theta_from - theta_to, MSL's phi_rel = phi(flange_b) -
          phi(flange_a); with from = flange_a the factor is -1.
  mode    a stick-slip mode copied as is (-1 backward, 0 stuck, 1 forward, 2 free)
  -mode   a mode of an element whose MSL w_rel is -w_rel of dtsim: forward and
          backward swap (+1 <-> -1), stuck 0 and free 2 stay.
The output has the column `time` and one column per MSL signal.
Dependency-free Python 3.
"""
import csv
import sys


def read_map(path):
    rows = []
    with open(path) as f:
        for ln, line in enumerate(f, 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            if len(parts) != 3:
                sys.exit(f"{path}:{ln}: expected 'DTSIM_COLUMN MSL_SIGNAL FACTOR', got {line!r}")
            col, sig, fac = parts
            if fac not in ("mode", "-mode"):
                try:
                    float(fac)
                except ValueError:
                    sys.exit(f"{path}:{ln}: factor must be a number, 'mode' or '-mode', got {fac!r}")
            rows.append((col, sig, fac))
    return rows


def convert(v, fac):
    if fac == "mode":
        return v
    if fac == "-mode":
        return -v if v in (-1.0, 1.0) else v
    return float(fac) * v


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__)
    src, mapf, out = argv[1:]
    mapping = read_map(mapf)
    with open(src, newline="") as f:
        rows = list(csv.reader(f))
    head = [h.strip() for h in rows[0]]
    idx = {h: i for i, h in enumerate(head)}
    if "time" not in idx:
        sys.exit(f"{src}: no 'time' column")
    for col, _, _ in mapping:
        if col not in idx:
            sys.exit(f"{src}: no column {col!r} (columns: {', '.join(head)})")
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + [sig for _, sig, _ in mapping])
        for r in rows[1:]:
            if not r:
                continue
            vals = [r[idx["time"]]]
            for col, _, fac in mapping:
                vals.append(repr(convert(float(r[idx[col]]), fac)))
            w.writerow(vals)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
