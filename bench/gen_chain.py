#!/usr/bin/python3
"""Write the dtsim benchmark chain model.

usage: /usr/bin/python3 bench/gen_chain.py N OUT.yaml [--shaft-only]
                         [--teeth T] [--G exact|approximate] [--alpha A]
                         [--k-tooth K] [--scale-teeth] [--t-end T]

N inertias n1..nN (J = 2e-3 kg m^2).  Link i (n_i -> n_{i+1}, i = 1..N-1) is a
spline when i % 10 == 5 (G exact, 20 teeth, k_tooth 2e5, c 2, backlash 1e-4,
linear spacing errors alpha 0.2), otherwise a shaft (k 1e5, c 1);
--shaft-only makes every link a shaft.  Torque on n1: 100 + 50 cos(2 pi 50 t);
drag damper c = 2 from nN to ground; from rest; t_end 0.2 s, rtol 1e-6,
atol 1e-9, dt_out 1e-4; sensors: speed of n1 (n1_speed) and of nN (nN_speed
with N the number, e.g. n1000_speed).

--teeth and --G vary the splines for the exact-vs-approximate G cost study
(e.g. 10, 100, 1000 teeth); --alpha sets the linear spacing-error step (in
units of the backlash), --k-tooth the tooth stiffness, --t-end the simulated
time.  With a fixed alpha and k_tooth, more teeth change nothing until the load
engages them all (about 7-10 of them engage here), so --scale-teeth instead
keeps the 20-tooth joint's total stiffness and error spread:
k_tooth = 20 * 2e5 / T and alpha = 19 * 0.2 / (T - 1); more teeth then mean
more, closer kinks of the exact G.
Only the standard library is used (the YAML is written by hand).
"""
import argparse
import sys

J = 2.0e-3
K_SHAFT, C_SHAFT = 1.0e5, 1.0
K_TOOTH, C_SPLINE, BACKLASH = 2.0e5, 2.0, 1.0e-4
C_DRAG = 2.0


def num(x):
    """A float as YAML text that every resolver reads as a float (1.0e-06, 100000.0)."""
    s = "%.10g" % x
    m, _, e = s.partition("e")
    if "." not in m:
        m += ".0"
    return m + ("e" + e if e else "")


def is_spline(i, shaft_only):
    """Link i (1-based, n_i -> n_{i+1}) is a spline?"""
    return (not shaft_only) and i % 10 == 5


def scaled_teeth(teeth):
    """k_tooth and alpha of a `teeth`-tooth joint with the total stiffness and
    spacing-error spread of the 20-tooth default."""
    k = 20 * K_TOOTH / teeth
    alpha = 19 * 0.2 / (teeth - 1) if teeth > 1 else 0.0
    return k, alpha


def chain_yaml(n, shaft_only=False, teeth=20, g="exact", alpha=0.2, t_end=0.2,
               dt_out=1.0e-4, rtol=1.0e-6, atol=1.0e-9, k_tooth=K_TOOTH):
    if n < 2:
        raise ValueError("N must be at least 2")
    out = []
    kind = "shaft-only" if shaft_only else "spline every 10th link"
    out.append("# dtsim benchmark chain: %d inertias, %s (bench/gen_chain.py)" % (n, kind))
    name = "chain%d%s" % (n, "_shafts" if shaft_only else "")
    if not shaft_only and (teeth != 20 or g != "exact" or alpha != 0.2 or k_tooth != K_TOOTH):
        name += "_t%d_%s" % (teeth, g)
    out.append("model: %s" % name)
    out.append("inertias:")
    for i in range(1, n + 1):
        out.append("  n%d: {J: %s}" % (i, num(J)))
    out.append("elements:")
    for i in range(1, n):
        if is_spline(i, shaft_only):
            out.append(
                "  sp%d: {type: spline, from: n%d, to: n%d, teeth: %d, k_tooth: %s, c: %s, "
                "backlash: %s, spacing_errors: {pattern: linear, alpha: %s}, G: %s}"
                % (i, i, i + 1, teeth, num(k_tooth), num(C_SPLINE), num(BACKLASH), num(alpha), g))
        else:
            out.append("  s%d: {type: shaft, from: n%d, to: n%d, k: %s, c: %s}"
                       % (i, i, i + 1, num(K_SHAFT), num(C_SHAFT)))
    out.append("  drag: {type: damper, from: n%d, to: ground, c: %s}" % (n, num(C_DRAG)))
    out.append("loads:")
    out.append("  - {on: n1, torque: {mean: 100.0, harmonics: "
               "[{freq: 50.0, amp: 50.0, phase: 0.0}]}}")
    out.append("sensors:")
    out.append("  n1_speed: {quantity: speed, of: n1}")
    out.append("  n%d_speed: {quantity: speed, of: n%d}" % (n, n))
    out.append("simulation: {t_end: %s, dt_out: %s, rtol: %s, atol: %s}"
               % (num(t_end), num(dt_out), num(rtol), num(atol)))
    return "\n".join(out) + "\n"


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("N", type=int, help="number of inertias (>= 2)")
    ap.add_argument("out", help="output YAML file ('-' for stdout)")
    ap.add_argument("--shaft-only", action="store_true", help="all links are shafts")
    ap.add_argument("--teeth", type=int, default=20, help="spline teeth (default 20)")
    ap.add_argument("--G", dest="g", choices=["exact", "approximate"], default="exact",
                    help="spline G function (default exact)")
    ap.add_argument("--alpha", type=float, default=0.2,
                    help="linear spacing-error step alpha (default 0.2)")
    ap.add_argument("--k-tooth", type=float, default=K_TOOTH,
                    help="tooth stiffness [N m/rad] (default 2e5)")
    ap.add_argument("--scale-teeth", action="store_true",
                    help="k_tooth = 4e6/T, alpha = 3.8/(T-1): same total stiffness and "
                         "error spread as 20 teeth (overrides --k-tooth/--alpha)")
    ap.add_argument("--t-end", type=float, default=0.2, help="simulated time [s] (default 0.2)")
    a = ap.parse_args(argv)
    if a.N < 2:
        ap.error("N must be at least 2")
    if a.teeth < 1:
        ap.error("--teeth must be positive")
    if a.alpha < 0:
        ap.error("--alpha must be non-negative")
    if a.k_tooth <= 0:
        ap.error("--k-tooth must be positive")
    if a.scale_teeth:
        a.k_tooth, a.alpha = scaled_teeth(a.teeth)
    text = chain_yaml(a.N, a.shaft_only, a.teeth, a.g, a.alpha, a.t_end, k_tooth=a.k_tooth)
    if a.out == "-":
        sys.stdout.write(text)
    else:
        with open(a.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
