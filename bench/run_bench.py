#!/usr/bin/python3
"""dtsim benchmark driver (called by bench/run_bench.sh BUILD_DIR).

usage: /usr/bin/python3 bench/run_bench.py BUILD_DIR [--quick] [--keep] [--no-spread] [--tight]
                                            [--timeout S] [--budget S]

BUILD_DIR holds ./dtsim and the bench executables (./ref_cvode_klu).  Models
are generated into a temporary directory (removed afterwards unless --keep).
Prints a markdown report to stdout; progress goes to stderr.

Sections
  1. dtsim on the benchmark chain, N = 10, 100, 1000, 10000
  2. dtsim vs the hand-written CVODE+KLU reference (shaft-only chains)
  3. spline G exact vs approximate, 10 / 100 / 1000 teeth (chain N = 100):
     a. teeth count only (k_tooth, alpha fixed), b. the same joint split into
     more teeth (gen_chain.py --scale-teeth)
  4. scipy solve_ivp (BDF) vs dtsim: gearbox (1 s) and the 1000 chain
  5. real-time factor of the gearbox example

Timing: dtsim's own `wall_time_s` (from --stats) when it reports one, else the
process wall time measured here; ref_cvode_klu and scipy_ref.py report their
own solve time.  Runs shorter than 0.5 s are repeated (best of 3).
A scipy Radau-vs-BDF run of the gearbox gives the solver-to-solver spread at
the same tolerances as an accuracy baseline (--no-spread skips it); --tight
adds a section 6 with the errors of dtsim and scipy against tight scipy
solutions (rtol 1e-10 / 1e-9), about 3 more minutes.
--quick drops N = 10000 and 1000 teeth; --timeout is per run (default 420 s,
and never more than the budget left plus a minute);
--budget (default 540 s) skips the remaining heavy runs once exceeded.
"""
import argparse
import glob
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PY = "/usr/bin/python3"
sys.dont_write_bytecode = True   # no __pycache__ in the repo
sys.path.insert(0, HERE)
import compare_csv  # noqa: E402
import gen_chain    # noqa: E402

T0 = time.perf_counter()
NOTES = []


def log(msg):
    print("[%6.1fs] %s" % (time.perf_counter() - T0, msg), file=sys.stderr, flush=True)


def note(msg):
    NOTES.append(msg)
    log("NOTE: " + msg)


class Budget:
    def __init__(self, seconds):
        self.seconds = seconds

    def left(self):
        return self.seconds - (time.perf_counter() - T0)


# ---------------------------------------------------------------------------
# running things
# ---------------------------------------------------------------------------
def run_proc(cmd, timeout):
    """Run cmd; returns (rc, stdout, stderr, wall_s). rc None on timeout (the
    process group it started is then killed)."""
    t = time.perf_counter()
    try:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             universal_newlines=True, start_new_session=True)
    except OSError as e:
        return -1, "", str(e), time.perf_counter() - t
    try:
        out, err = p.communicate(timeout=timeout)
        return p.returncode, out, err, time.perf_counter() - t
    except subprocess.TimeoutExpired:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except OSError:
            pass
        out, err = p.communicate()
        return None, out or "", err or "", time.perf_counter() - t


STAT_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_ ]*?)\s*[:=]\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)")
KV_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)=([^\s]+)")


def parse_stats(text):
    st = {}
    for line in text.splitlines():
        m = STAT_RE.match(line)
        if m:
            key = m.group(1).strip().replace(" ", "_").lower()
            try:
                st[key] = float(m.group(2))
            except ValueError:
                pass
    return st


def parse_kv(text):
    d = {}
    for k, v in KV_RE.findall(text):
        try:
            d[k] = float(v)
        except ValueError:
            d[k] = v
    return d


def repeat(fn, first):
    """Best of 3 for short runs: fn() -> result dict with 'wall'."""
    best = first
    if first.get("ok") and first["wall"] < 0.5:
        for _ in range(2):
            r = fn()
            if r.get("ok") and r["wall"] < best["wall"]:
                best = r
    return best


def dtsim_run(build, model, csv, timeout, tag):
    def once():
        rc, out, err, wall = run_proc([os.path.join(build, "dtsim"), "run", model, "-o", csv,
                                       "--stats"], timeout)
        r = {"ok": rc == 0, "rc": rc, "proc_wall": wall, "csv": csv}
        st = parse_stats(err) if rc == 0 else {}
        r["stats"] = st
        r["wall"] = st.get("wall_time_s", wall)
        r["wall_src"] = "stats" if "wall_time_s" in st else "process"
        r["steps"] = st.get("steps")
        if rc != 0:
            why = "timeout after %.0f s" % timeout if rc is None else "exit %s" % rc
            tail = " | ".join((err or out).strip().splitlines()[-3:])
            note("dtsim %s failed (%s): %s" % (tag, why, tail[:300]))
        elif r["steps"] is None:
            note("dtsim %s: no `steps:` in --stats output" % tag)
        return r
    log("dtsim %s" % tag)
    return repeat(once, once())


def ref_run(build, n, csv, timeout):
    exe = os.path.join(build, "ref_cvode_klu")

    def once():
        rc, out, err, wall = run_proc([exe, str(n), csv], timeout)
        kv = parse_kv(out) if rc == 0 else {}
        r = {"ok": rc == 0 and "wall_s" in kv, "rc": rc, "proc_wall": wall, "csv": csv,
             "wall": kv.get("wall_s", wall), "steps": kv.get("steps"), "kv": kv}
        if not r["ok"]:
            note("ref_cvode_klu %d failed (rc %s): %s" % (n, rc, (err or out).strip()[:300]))
        return r
    log("ref_cvode_klu %d" % n)
    return repeat(once, once())


def scipy_run(args, csv, timeout, tag):
    log("scipy %s" % tag)
    rc, out, err, wall = run_proc([PY, os.path.join(HERE, "scipy_ref.py")] + args +
                                  ["--csv", csv], timeout)
    kv = parse_kv(out) if rc == 0 else {}
    r = {"ok": rc == 0 and "wall_s" in kv, "wall": kv.get("wall_s", wall),
         "steps": kv.get("steps"), "kv": kv, "csv": csv}
    if not r["ok"]:
        why = "timeout after %.0f s" % timeout if rc is None else "exit %s" % rc
        note("scipy %s failed (%s): %s" % (tag, why, (err or out).strip()[-300:]))
    return r


def max_rel(a, b, skip=0.0):
    """Max over sensors of max|a-b| / max|b| (see compare_csv.py)."""
    if not (a.get("ok") and b.get("ok")):
        return None
    try:
        res = compare_csv.compare(a["csv"], b["csv"], skip)
    except Exception as e:  # noqa: BLE001 - report, do not abort the benchmark
        note("trajectory comparison %s vs %s failed: %s" % (a["csv"], b["csv"], e))
        return None
    if not res:
        note("no common sensor columns in %s and %s" % (a["csv"], b["csv"]))
        return None
    return res


# ---------------------------------------------------------------------------
# formatting
# ---------------------------------------------------------------------------
def f(x, fmt="%.3g"):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, str):
        return x
    return fmt % x


def fi(x):
    return "-" if x is None else "%d" % x


def per_step_ns(r, n):
    if not r or not r.get("ok") or not r.get("steps"):
        return None
    return 1e9 * r["wall"] / (r["steps"] * n)


def ratio(a, b):
    if a is None or b is None or b == 0:
        return None
    return a / b


def status(r):
    if r is None:
        return "skipped"
    if r.get("ok"):
        return None
    return "timeout" if r.get("rc") is None else "FAIL"


def table(head, rows):
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def rel_cell(res):
    if res is None:
        return "-"
    return "%.2g" % max(x[3] for x in res)


def rel_detail(res):
    if res is None:
        return "-"
    return ", ".join("%s %.2g" % (x[0], x[3]) for x in res)


def t_end_of(path):
    try:
        import yaml
        with open(path) as fh:
            d = yaml.safe_load(fh)
        return float(d["simulation"]["t_end"])
    except Exception:  # noqa: BLE001 - fall back on a regex
        with open(path) as fh:
            m = re.search(r"t_end\s*:\s*([-+0-9.eE]+)", fh.read())
        return float(m.group(1)) if m else None


# ---------------------------------------------------------------------------
def main(argv):
    ap = argparse.ArgumentParser(description="dtsim benchmarks")
    ap.add_argument("build", help="build directory with ./dtsim and ./ref_cvode_klu")
    ap.add_argument("--quick", action="store_true", help="skip N=10000 and 1000 teeth")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    ap.add_argument("--timeout", type=float, default=420.0, help="per run [s] (default 420)")
    ap.add_argument("--no-spread", action="store_true",
                    help="skip the scipy Radau-vs-BDF accuracy baseline (gearbox, ~12 s)")
    ap.add_argument("--tight", action="store_true",
                    help="also solve gearbox and 1000 chain with scipy at tight tolerances "
                         "and report both solvers' errors (adds ~3 min; not in the budget)")
    ap.add_argument("--budget", type=float, default=540.0,
                    help="skip remaining heavy runs after this many seconds (default 540)")
    a = ap.parse_args(argv)
    build = os.path.abspath(a.build)
    budget = Budget(a.budget)
    have_dtsim = os.access(os.path.join(build, "dtsim"), os.X_OK)
    have_ref = os.access(os.path.join(build, "ref_cvode_klu"), os.X_OK)
    if not have_dtsim:
        note("%s/dtsim not found or not executable: dtsim columns are empty" % build)
    if not have_ref:
        note("%s/ref_cvode_klu not found: reference columns are empty" % build)
    tmp = tempfile.mkdtemp(prefix="dtsim_bench_")
    log("models and trajectories in %s" % tmp)
    try:
        return bench(a, build, budget, have_dtsim, have_ref, tmp)
    finally:
        if a.keep:
            log("kept %s" % tmp)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def gen(tmp, name, n, **kw):
    path = os.path.join(tmp, name + ".yaml")
    with open(path, "w") as fh:
        fh.write(gen_chain.chain_yaml(n, **kw))
    return path


def bench(a, build, budget, have_dtsim, have_ref, tmp):
    chain_ns = [10, 100, 1000] + ([] if a.quick else [10000])
    teeth_list = [10, 100] + ([] if a.quick else [1000])
    heavy_ok = lambda: budget.left() > 0  # noqa: E731
    report = ["# dtsim benchmarks", "",
              "Build: `%s`; %s; %d CPUs; generated models in a temporary directory." % (
                  build, time.strftime("%Y-%m-%d %H:%M"), os.cpu_count() or 0), ""]

    def dts(model, tag, heavy=False):
        if not have_dtsim:
            return None
        if heavy and not heavy_ok():
            note("dtsim %s skipped: time budget exhausted" % tag)
            return None
        base = os.path.splitext(os.path.basename(model))[0]
        csv = os.path.join(tmp, base + ".dtsim.csv")   # never next to a repo model
        # a run may use the rest of the budget (plus a minute), never more than --timeout
        tmo = min(a.timeout, max(30.0, budget.left() + 60.0))
        return dtsim_run(build, model, csv, tmo, tag)

    def ok(r):
        return bool(r and r.get("ok"))

    def stat(r, key):
        return fi(((r or {}).get("stats") or {}).get(key))

    # ---- runs (the long N = 10000 spline chain last, so that a tight budget
    # ---- cuts it rather than the rest) ------------------------------------
    chain = {}
    for n in chain_ns:
        if n < 10000:
            chain[n] = dts(gen(tmp, "chain%d" % n, n), "chain %d" % n)

    shafts = {}
    for n in chain_ns:
        m = gen(tmp, "shafts%d" % n, n, shaft_only=True)
        ref = ref_run(build, n, os.path.join(tmp, "shafts%d.ref.csv" % n), a.timeout) \
            if have_ref else None
        shafts[n] = (ref, dts(m, "shaft-only chain %d" % n, heavy=n >= 10000))

    ng = 100
    gstudy = {}
    for scaled in (False, True):
        for teeth in teeth_list:
            kt, al = gen_chain.scaled_teeth(teeth) if scaled else (gen_chain.K_TOOTH, 0.2)
            for g in ("exact", "approximate"):
                name = "g_%s_%d%s" % (g, teeth, "_scaled" if scaled else "")
                m = gen(tmp, name, ng, teeth=teeth, g=g, alpha=al, k_tooth=kt)
                gstudy[scaled, teeth, g] = dts(m, "chain %d, %d teeth%s, G %s" % (
                    ng, teeth, " (scaled)" if scaled else "", g), heavy=True)

    gb_model = os.path.join(HERE, "gearbox_bench.yaml")
    gb_d = dts(gb_model, "gearbox")
    cases = [("gearbox (1 s)", ["gearbox"], gb_d, os.path.join(tmp, "gearbox.scipy.csv"))]
    if 1000 in chain:
        cases.append(("chain 1000 (0.2 s)", ["chain", "1000"], chain[1000],
                      os.path.join(tmp, "chain1000.scipy.csv")))
    scipy_res = []
    for label, args, d, csv in cases:
        if not heavy_ok():
            note("scipy %s skipped: time budget exhausted" % label)
            scipy_res.append(None)
        else:
            scipy_res.append(scipy_run(args, csv, a.timeout, label))
    rad = None
    if not a.no_spread and ok(scipy_res[0]) and heavy_ok():
        rad = scipy_run(["gearbox", "--method", "Radau"], os.path.join(tmp, "gearbox.radau.csv"),
                        a.timeout, "gearbox Radau")

    examples = sorted(glob.glob(os.path.join(ROOT, "examples", "gearbox*.yaml")))
    rtf_runs = [("bench/gearbox_bench.yaml", gb_model, gb_d)]
    for ex in examples:
        rtf_runs.append((os.path.relpath(ex, ROOT), ex, dts(ex, os.path.relpath(ex, ROOT))))

    if 10000 in chain_ns:
        chain[10000] = dts(gen(tmp, "chain10000", 10000), "chain 10000", heavy=True)

    # ---- 1. chains --------------------------------------------------------------
    rows = []
    for n in chain_ns:
        r = chain.get(n)
        rows.append(["%d" % n, status(r) or "ok", f(r["wall"] if ok(r) else None),
                     f(r["proc_wall"] if ok(r) else None),
                     stat(r, "steps"), stat(r, "rhs_evals"), stat(r, "jac_evals"),
                     stat(r, "events"), f(per_step_ns(r, n), "%.0f")])
    report += ["## 1. dtsim on the benchmark chain (spline every 10th link, 0.2 s)", "",
               table(["N", "status", "wall_s", "process_s", "steps", "rhs_evals", "jac_evals",
                      "events", "ns/step/inertia"], rows), "",
               "wall_s: dtsim's `wall_time_s` (--stats) if reported, else the process "
               "time; process_s includes start-up and model loading.", ""]

    # ---- 2. shaft-only: dtsim vs reference -----------------------------------------
    rows = []
    for n in chain_ns:
        ref, d = shafts[n]
        pr, pd = per_step_ns(ref, n), per_step_ns(d, n)
        rows.append(["%d" % n, fi((ref or {}).get("steps")), f(ref["wall"] if ok(ref) else None),
                     f(pr, "%.0f"), status(d) or fi(d.get("steps")),
                     f(d["wall"] if ok(d) else None), f(pd, "%.0f"), f(ratio(pd, pr), "%.2f"),
                     f(ratio(d["wall"], ref["wall"]) if ok(d) and ok(ref) else None, "%.3g"),
                     rel_cell(max_rel(d or {}, ref or {}))])
    report += ["## 2. dtsim vs hand-written CVODE+KLU (`ref_cvode_klu`), shaft-only chain", "",
               table(["N", "ref steps", "ref wall_s", "ref ns/step/inertia", "dtsim steps",
                      "dtsim wall_s", "dtsim ns/step/inertia", "ratio per step per inertia",
                      "ratio wall", "max rel diff"], rows), "",
               "Ratios are dtsim / reference; max rel diff = max over sensors of "
               "max_t|dtsim - ref| / max_t|ref|.", ""]

    # ---- 3. exact vs approximate G ---------------------------------------------------
    nspl = len([i for i in range(1, ng) if i % 10 == 5])
    for scaled in (False, True):
        rows = []
        for teeth in teeth_list:
            e, p = gstudy[scaled, teeth, "exact"], gstudy[scaled, teeth, "approximate"]
            kt, al = gen_chain.scaled_teeth(teeth) if scaled else (gen_chain.K_TOOTH, 0.2)
            rows.append(["%d" % teeth, "%.4g" % kt, "%.4g" % al,
                         status(e) or f(e["wall"]), stat(e, "steps"), stat(e, "events"),
                         status(p) or f(p["wall"]), stat(p, "steps"), stat(p, "events"),
                         f(ratio(e["wall"], p["wall"]) if ok(e) and ok(p) else None, "%.2f"),
                         f(ratio(per_step_ns(e, ng), per_step_ns(p, ng)), "%.2f"),
                         rel_cell(max_rel(p or {}, e or {}))])
        head = ["teeth", "k_tooth", "alpha", "exact wall_s", "exact steps", "exact events",
                "approx wall_s", "approx steps", "approx events", "ratio wall exact/approx",
                "ratio per step", "approx vs exact rel diff"]
        if not scaled:
            report += ["## 3a. Spline G: exact vs approximate, teeth count only "
                       "(chain N = %d, %d splines, 0.2 s)" % (ng, nspl), "",
                       table(head, rows), "",
                       "k_tooth and alpha fixed: only the first ~10 teeth ever engage at "
                       "this load, so G (and the cost) hardly depend on the teeth count.", ""]
        else:
            report += ["## 3b. Spline G: exact vs approximate, same joint split into more "
                       "teeth (k_tooth = 4e6/n, alpha = 3.8/(n-1))", "",
                       table(head, rows), "",
                       "Same total stiffness and spacing-error spread as the 20-tooth "
                       "joint: the exact G has n kinks over the same range, which the "
                       "solver must cross; the approximate G is smooth between +-1 and "
                       "+-(1+span).  The rel diff column is a model difference (the "
                       "approximate G is a smoothed model), not a solver error.", ""]

    # ---- 4. scipy vs dtsim --------------------------------------------------------------
    rows = []
    for (label, args, d, csv), sr in zip(cases, scipy_res):
        res = max_rel(d or {}, sr or {})
        rows.append([label, "BDF", status(sr) or f(sr["wall"]), fi((sr or {}).get("steps")),
                     status(d) or f(d["wall"]), stat(d, "steps"),
                     f(ratio(sr["wall"], d["wall"]) if ok(sr) and ok(d) else None, "%.2f"),
                     rel_cell(res), rel_detail(res)])
    if rad is not None:
        base = max_rel(rad, scipy_res[0])
        rows.append(["baseline: scipy Radau vs scipy BDF, gearbox", "Radau",
                     status(rad) or f(rad["wall"]), fi(rad.get("steps")), "-", "-", "-",
                     rel_cell(base), rel_detail(base)])
    report += ["## 4. scipy solve_ivp vs dtsim", "",
               table(["case", "scipy method", "scipy wall_s", "scipy steps", "dtsim wall_s",
                      "dtsim steps", "speed-up (scipy/dtsim)", "max rel diff",
                      "per sensor"], rows), "",
               "scipy: BDF, rtol 1e-6, atol 1e-9, analytic sparse Jacobian "
               "(bench/scipy_ref.py); the gearbox bearing's Coulomb friction is "
               "regularised there (tanh(w/1e-3)).  rel diff = max_t|dtsim - scipy| / "
               "max_t|scipy| per sensor; angle-difference sensors (shaft_torque) carry "
               "the rtol of the absolute angles and differ most.  The Radau-vs-BDF row "
               "is the spread between two scipy solvers at the same tolerances.", ""]

    # ---- 5. real-time factor ---------------------------------------------------------------
    rows = []
    for label, path, d in rtf_runs:
        te = t_end_of(path)
        wall = d["wall"] if ok(d) else None
        rows.append([label, f(te), status(d) or f(wall), f(d["proc_wall"] if ok(d) else None),
                     f(ratio(te, wall), "%.1f"),
                     f(ratio(te, d["proc_wall"]) if ok(d) else None, "%.1f")])
    report += ["## 5. Gearbox real-time factor (simulated time / wall time)", "",
               table(["model", "t_end_s", "wall_s", "process_s", "real-time factor",
                      "RTF incl. start-up"], rows), ""]

    # ---- 6. (optional) errors against a tight reference -------------------------------
    if a.tight:
        rows = []
        tight_args = {"gearbox (1 s)": ["--rtol", "1e-10", "--atol", "1e-13"],
                      "chain 1000 (0.2 s)": ["--rtol", "1e-9", "--atol", "1e-12"]}
        for (label, args, d, csv), sr in zip(cases, scipy_res):
            if not ok(d):
                continue
            tr = scipy_run(args + tight_args[label], csv[:-4] + ".tight.csv", 2 * a.timeout,
                           label + " tight")
            ed, es = max_rel(d, tr), max_rel(sr or {}, tr)
            rows.append([label, " ".join(tight_args[label]), rel_cell(ed), rel_detail(ed),
                         rel_cell(es), rel_detail(es)])
        report += ["## 6. Error against a tight scipy BDF reference (--tight)", "",
                   table(["case", "reference tolerances", "dtsim max rel err", "dtsim per sensor",
                          "scipy (1e-6) max rel err", "scipy per sensor"], rows), ""]

    if NOTES:
        report += ["## Notes", ""] + ["- " + n for n in NOTES] + [""]
    report.append("Total benchmark time: %.0f s." % (time.perf_counter() - T0))
    print("\n".join(report))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
