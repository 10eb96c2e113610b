#!/usr/bin/python3
"""Independent scipy.integrate.solve_ivp references for the dtsim benchmarks.

usage (always with Debian's /usr/bin/python3, which has numpy and scipy):
  /usr/bin/python3 bench/scipy_ref.py gearbox [--csv OUT.csv] [--method BDF]
  /usr/bin/python3 bench/scipy_ref.py chain N [--shaft-only] [--csv OUT.csv] [--method BDF]
  /usr/bin/python3 bench/scipy_ref.py all [--csv-dir DIR]   (gearbox, then the 1000 chain)
  --rtol/--atol override the benchmark tolerances (1e-6/1e-9), e.g. for a tight
  reference solution.

(a) gearbox: the model of bench/gearbox_bench.yaml, 1 s from rest, no load
    torque on `load`; sensors motor_speed, load_speed, shaft_torque (torque of
    input_shaft) at dt_out 2e-4.
(b) chain N: the model of `bench/gen_chain.py N` (a spline every 10th link;
    --shaft-only: all shafts, the model of bench/ref_cvode_klu.c), 0.2 s from
    rest; sensors n1_speed, nN_speed at dt_out 1e-4.

The physics is written out here from the model definition, sharing no code with
dtsim.  Method: BDF (variable order 1-5, Newton with an analytic sparse
Jacobian and a sparse LU), the same family as CVODE's BDF, so step counts are
comparable; --method Radau (also stiff, sparse Jacobian) or LSODA (dense
Jacobian here) are available for cross-checks.  rtol 1e-6, atol 1e-9.

Prints one line per case:
  case=.. method=.. wall_s=.. steps=.. nfev=.. njev=.. nlu=.. final_<sensor>=.. ...
wall_s is the solve_ivp call only (no import, no CSV writing).  The CSV has
the columns time,<sensor>,... like `dtsim run`.
"""
import argparse
import math
import sys
import time

import numpy as np
import scipy.sparse as sp
from scipy.integrate import solve_ivp, BDF, Radau, LSODA

RTOL, ATOL = 1.0e-6, 1.0e-9


# ----------------------------------------------------------------------------
# Spline joint displacement function, exact form (Kahraman 2001, eq. 9b):
#   G(x) = sum_i [max(0, x - 1 - alpha_i) - max(0, -x - 1 - alpha'_i)]
# alpha_i = (i-1)*alpha (linear pattern), alpha'_i = max_j alpha_j - alpha_i.
# dG/dx = number of teeth in contact.
# ----------------------------------------------------------------------------
class SplineG:
    def __init__(self, teeth, alpha):
        self.ap = np.arange(teeth, dtype=float) * alpha          # alpha_i
        self.an = self.ap.max() - self.ap                         # alpha'_i

    def eval(self, x):
        """G and dG/dx for an array x (vectorised over x and the teeth)."""
        x = np.asarray(x, dtype=float)[..., None]
        up = x - 1.0 - self.ap
        dn = -x - 1.0 - self.an
        g = np.maximum(up, 0.0).sum(axis=-1) - np.maximum(dn, 0.0).sum(axis=-1)
        dg = (up > 0.0).sum(axis=-1) + (dn > 0.0).sum(axis=-1)
        return g, dg.astype(float)


def harmonic_load(mean, amp, freq):
    w = 2.0 * math.pi * freq
    return lambda t: mean + amp * math.cos(w * t)


# ----------------------------------------------------------------------------
# (a) gearbox
# ----------------------------------------------------------------------------
class Gearbox:
    """State y = (theta_motor, w_motor, theta_hub, w_hub, ..., theta_load, w_load).

    Conventions: phi = theta_from - theta_to, element torque T acts +T on `to`
    and -T on `from`.  Gear mesh: delta = r_from theta_from - r_to theta_to,
    F = k gb(delta) + c d(delta)/dt (gb: dead zone of half-width backlash),
    torque -r_from F on from, +r_to F on to.

    Coulomb friction of the bearing `brg` (gear -> ground, 0.5 N m) is
    REGULARISED here as -T_f tanh(w_gear / 1e-3 rad/s): dtsim models true
    stick-slip, this smooth stand-in is only a reference for speed and accuracy
    (the gear leaves the stuck state within microseconds and never returns to
    zero speed, so the difference is confined to the first instants).
    """
    names = ["motor", "hub", "pinion", "gear", "load"]
    J = np.array([0.02, 5.0e-4, 1.0e-3, 8.0e-3, 0.5])
    k_in, c_in = 1.5e4, 0.3                       # input_shaft motor -> hub
    sp_teeth, sp_kt, sp_c, sp_a, sp_alpha = 24, 4.0e5, 1.0, 2.0e-4, 0.3   # sp1 hub -> pinion
    m_rf, m_rt, m_k, m_c, m_b = 0.03, 0.09, 2.0e8, 2.0e3, 0.0            # m1 pinion -> gear
    m_teeth, m_amp, m_phase = 20, 0.0, 0.0
    k_out, c_out = 4.0e4, 1.0                     # out_shaft gear -> load
    c_drag = 0.05                                 # drag load -> ground
    f_torque, f_eps = 0.5, 1.0e-3                 # brg gear -> ground (regularised)
    t_end, dt_out = 1.0, 2.0e-4
    sensors = ["motor_speed", "load_speed", "shaft_torque"]

    def __init__(self):
        self.G = SplineG(self.sp_teeth, self.sp_alpha)
        self.load = harmonic_load(50.0, 30.0, 60.0)
        self.n = 10

    def _mesh(self, thp, wp, thg, wg):
        """Mesh force, dF/d(delta), dF/d(ddelta), and the stiffness modulation."""
        delta = self.m_rf * thp - self.m_rt * thg
        dd = self.m_rf * wp - self.m_rt * wg
        b = self.m_b
        if delta > b:
            gb, dgb = delta - b, 1.0
        elif delta < -b:
            gb, dgb = delta + b, 1.0
        else:
            gb, dgb = 0.0, 0.0
        arg = self.m_teeth * thp + self.m_phase
        kk = self.m_k * (1.0 + self.m_amp * math.cos(arg))
        dkk_dthp = -self.m_k * self.m_amp * self.m_teeth * math.sin(arg)
        F = kk * gb + self.m_c * dd
        return F, kk * dgb, self.m_c, dkk_dthp * gb

    def fun(self, t, y):
        th, w = y[0::2], y[1::2]
        M, H, P, Gr, L = 0, 1, 2, 3, 4
        acc = np.zeros(5)
        acc[M] += self.load(t)
        T = self.k_in * (th[M] - th[H]) + self.c_in * (w[M] - w[H])
        acc[M] -= T; acc[H] += T
        a = self.sp_a
        g, _ = self.G.eval((th[H] - th[P]) / a)
        T = self.sp_kt * a * float(g) + self.sp_c * (w[H] - w[P])
        acc[H] -= T; acc[P] += T
        F, _, _, _ = self._mesh(th[P], w[P], th[Gr], w[Gr])
        acc[P] -= self.m_rf * F; acc[Gr] += self.m_rt * F
        T = self.k_out * (th[Gr] - th[L]) + self.c_out * (w[Gr] - w[L])
        acc[Gr] -= T; acc[L] += T
        acc[L] -= self.c_drag * w[L]
        acc[Gr] -= self.f_torque * math.tanh(w[Gr] / self.f_eps)
        dy = np.empty(10)
        dy[0::2] = w
        dy[1::2] = acc / self.J
        return dy

    def jac(self, t, y):
        th, w = y[0::2], y[1::2]
        Jm = np.zeros((10, 10))
        for i in range(5):
            Jm[2 * i, 2 * i + 1] = 1.0

        def two_node(i, j, k, c):  # T = k (th_i - th_j) + c (w_i - w_j), -T on i, +T on j
            for row, s in ((i, -1.0), (j, 1.0)):
                r = 2 * row + 1
                Jm[r, 2 * i] += s * k; Jm[r, 2 * j] -= s * k
                Jm[r, 2 * i + 1] += s * c; Jm[r, 2 * j + 1] -= s * c

        two_node(0, 1, self.k_in, self.c_in)
        _, dg = self.G.eval((th[1] - th[2]) / self.sp_a)
        two_node(1, 2, self.sp_kt * float(dg), self.sp_c)
        F, dFd, dFdd, dFthp = self._mesh(th[2], w[2], th[3], w[3])
        # F depends on delta = rf thp - rt thg (and on thp via the modulation)
        dF = np.zeros(10)
        dF[4] = dFd * self.m_rf + dFthp; dF[6] = -dFd * self.m_rt
        dF[5] = dFdd * self.m_rf; dF[7] = -dFdd * self.m_rt
        Jm[5, :] -= self.m_rf * dF
        Jm[7, :] += self.m_rt * dF
        two_node(3, 4, self.k_out, self.c_out)
        Jm[9, 9] -= self.c_drag
        Jm[7, 7] -= self.f_torque / self.f_eps * (1.0 - math.tanh(w[3] / self.f_eps) ** 2)
        Jm[1::2, :] /= self.J[:, None]
        return Jm

    def sensor_values(self, Y):
        """Sensors from the state trajectory Y (10 x nt)."""
        th, w = Y[0::2], Y[1::2]
        shaft_torque = self.k_in * (th[0] - th[1]) + self.c_in * (w[0] - w[1])
        return [w[0], w[4], shaft_torque]


# ----------------------------------------------------------------------------
# (b) the benchmark chain (bench/gen_chain.py)
# ----------------------------------------------------------------------------
class Chain:
    """State y = (theta_1, w_1, ..., theta_N, w_N); link i (n_i -> n_{i+1}) is a
    spline if i % 10 == 5 (unless shaft_only), else a shaft."""
    J = 2.0e-3
    k_sh, c_sh = 1.0e5, 1.0
    teeth, k_tooth, c_sp, a, alpha = 20, 2.0e5, 2.0, 1.0e-4, 0.2
    c_drag = 2.0
    t_end, dt_out = 0.2, 1.0e-4

    def __init__(self, n, shaft_only=False, t_end=None):
        if n < 2:
            raise ValueError("N must be at least 2")
        self.N = n
        self.n = 2 * n
        if t_end is not None:
            self.t_end = t_end
        link = np.arange(1, n)                           # 1-based link numbers
        self.spl = np.zeros(n - 1, bool) if shaft_only else (link % 10 == 5)
        self.isp = np.nonzero(self.spl)[0]
        self.ish = np.nonzero(~self.spl)[0]
        self.G = SplineG(self.teeth, self.alpha)
        self.load = harmonic_load(100.0, 50.0, 50.0)
        self.sensors = ["n1_speed", "n%d_speed" % n]
        # Jacobian pattern (COO, duplicates summed by scipy) ---------------
        i = np.arange(n - 1)                             # link from node i to i+1 (0-based)
        th_f, w_f, th_t, w_t = 2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3
        # entries per link: rows w_f (-T) and w_t (+T), columns th_f, th_t, w_f, w_t
        rows = np.concatenate([w_f, w_f, w_f, w_f, w_t, w_t, w_t, w_t])
        cols = np.concatenate([th_f, th_t, w_f, w_t, th_f, th_t, w_f, w_t])
        kin_r = 2 * np.arange(n)
        self.rows = np.concatenate([rows, kin_r, [2 * n - 1]])
        self.cols = np.concatenate([cols, kin_r + 1, [2 * n - 1]])
        self.sign = np.array([-1, 1, -1, 1, 1, -1, 1, -1], float)

    def link_torques(self, th, w):
        phi = th[:-1] - th[1:]
        dphi = w[:-1] - w[1:]
        T = np.empty(self.N - 1)
        dk = np.empty(self.N - 1)
        T[self.ish] = self.k_sh * phi[self.ish] + self.c_sh * dphi[self.ish]
        dk[self.ish] = self.k_sh
        if self.isp.size:
            g, dg = self.G.eval(phi[self.isp] / self.a)
            T[self.isp] = self.k_tooth * self.a * g + self.c_sp * dphi[self.isp]
            dk[self.isp] = self.k_tooth * dg
        dc = np.where(self.spl, self.c_sp, self.c_sh)
        return T, dk, dc

    def fun(self, t, y):
        th, w = y[0::2], y[1::2]
        T, _, _ = self.link_torques(th, w)
        acc = np.zeros(self.N)
        acc[:-1] -= T
        acc[1:] += T
        acc[0] += self.load(t)
        acc[-1] -= self.c_drag * w[-1]
        dy = np.empty(self.n)
        dy[0::2] = w
        dy[1::2] = acc / self.J
        return dy

    def jac(self, t, y):
        th, w = y[0::2], y[1::2]
        _, dk, dc = self.link_torques(th, w)
        dk, dc = dk / self.J, dc / self.J
        s = self.sign
        data = np.concatenate([s[0] * dk, s[1] * dk, s[2] * dc, s[3] * dc,
                               s[4] * dk, s[5] * dk, s[6] * dc, s[7] * dc,
                               np.ones(self.N), [-self.c_drag / self.J]])
        return sp.csc_matrix((data, (self.rows, self.cols)), shape=(self.n, self.n))

    def sensor_values(self, Y):
        return [Y[1], Y[2 * self.N - 1]]


# ----------------------------------------------------------------------------
# driver
# ----------------------------------------------------------------------------
METHODS = {"BDF": BDF, "Radau": Radau, "LSODA": LSODA}


def counting(base):
    """The solver class with a count of accepted steps (solve_ivp does not
    report it): each successful _step_impl is one accepted step."""
    class Counting(base):
        accepted = 0

        def _step_impl(self):
            ok, msg = super()._step_impl()
            if ok:
                Counting.accepted += 1
            return ok, msg
    Counting.__name__ = base.__name__
    return Counting


def run(case, model, method="BDF", csv=None, rtol=RTOL, atol=ATOL):
    y0 = np.zeros(model.n)                      # from rest
    nout = int(round(model.t_end / model.dt_out))
    t_eval = np.arange(nout + 1) * model.dt_out
    t_eval[-1] = model.t_end
    cls = counting(METHODS[method])
    kw = {}
    if method != "LSODA":
        kw["jac"] = model.jac
    else:   # LSODA takes a dense Jacobian; fine for the gearbox only
        kw["jac"] = (lambda t, y: model.jac(t, y).toarray()) if isinstance(model, Chain) \
            else model.jac
    t0 = time.perf_counter()
    sol = solve_ivp(model.fun, (0.0, model.t_end), y0, method=cls, t_eval=t_eval,
                    rtol=rtol, atol=atol, **kw)
    wall = time.perf_counter() - t0
    if sol.status != 0:
        print("case=%s method=%s FAILED: %s" % (case, method, sol.message), file=sys.stderr)
        return 1
    vals = model.sensor_values(sol.y)
    line = ["case=%s" % case, "method=%s" % method, "rtol=%g" % rtol, "atol=%g" % atol,
            "wall_s=%.6f" % wall,
            "steps=%d" % cls.accepted, "nfev=%d" % sol.nfev, "njev=%d" % sol.njev,
            "nlu=%d" % sol.nlu]
    line += ["final_%s=%.10g" % (s, v[-1]) for s, v in zip(model.sensors, vals)]
    print(" ".join(line), flush=True)
    if csv:
        with open(csv, "w") as f:
            f.write("time," + ",".join(model.sensors) + "\n")
            cols = np.vstack([sol.t] + list(vals)).T
            for row in cols:
                f.write(",".join("%.10g" % v for v in row) + "\n")
    return 0


def main(argv):
    ap = argparse.ArgumentParser(description="scipy solve_ivp references for dtsim benchmarks")
    sub = ap.add_subparsers(dest="case", required=True)
    g = sub.add_parser("gearbox", help="(a) the gearbox, 1 s from rest")
    c = sub.add_parser("chain", help="(b) the benchmark chain, 0.2 s from rest")
    c.add_argument("N", type=int)
    c.add_argument("--shaft-only", action="store_true")
    c.add_argument("--t-end", type=float, default=None)
    a = sub.add_parser("all", help="gearbox and the 1000 chain")
    for p in (g, c, a):
        p.add_argument("--method", choices=sorted(METHODS), default="BDF")
        p.add_argument("--rtol", type=float, default=RTOL, help="default 1e-6 (the benchmark's)")
        p.add_argument("--atol", type=float, default=ATOL, help="default 1e-9 (the benchmark's)")
    for p in (g, c):
        p.add_argument("--csv", default=None, help="trajectory CSV (time + sensors at dt_out)")
    a.add_argument("--csv-dir", default=None, help="write gearbox.csv and chain1000.csv here")
    args = ap.parse_args(argv)
    if args.case == "gearbox":
        return run("gearbox", Gearbox(), args.method, args.csv, args.rtol, args.atol)
    if args.case == "chain":
        name = "chain%d%s" % (args.N, "_shafts" if args.shaft_only else "")
        return run(name, Chain(args.N, args.shaft_only, args.t_end), args.method, args.csv,
                   args.rtol, args.atol)
    import os
    d = args.csv_dir
    rc = run("gearbox", Gearbox(), args.method, d and os.path.join(d, "gearbox.csv"),
             args.rtol, args.atol)
    rc |= run("chain1000", Chain(1000), args.method, d and os.path.join(d, "chain1000.csv"),
              args.rtol, args.atol)
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
