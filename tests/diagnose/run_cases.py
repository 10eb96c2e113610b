#!/usr/bin/python3
"""Run `dtsim diagnose` on the cases written by gen_cases.py and score the verdicts.

    /usr/bin/python3 tests/diagnose/run_cases.py CASEDIR --dtsim build/dtsim [--out RESULTS.md]
                     [--jobs 1] [--timeout 1800] [--only SUBSTRING] [--strict-element]

For every CASEDIR/*/case.json it runs
    dtsim diagnose nominal.yaml --data REC.csv --validate REC_validate.csv --json diagnose.json
in the case directory, measures the wall time and checks
  * the verdict: right effect, right element (for `none`: effect none, element null);
  * the verdict's hypothesis (the first entry of "hypotheses" with the verdict's element and
    effect) has "validated": true (the fit improves on the held-out recording);
  * its parameters against the true ones: spline_clearance backlash and alpha, coulomb_friction
    torque within 10 %; all others within 15 % (phases: wrapped difference <= 0.15 rad);
    missing_compliance: the reported k against the true joint stiffness teeth * k_tooth of the
    G: linear joint in the TRUE model (T = teeth * k_tooth * phi).
Prints per-case results, the confusion matrix (rows: true effect@element, columns: verdicts),
the run times and `N passed, M failed`; exit status 0 only if every case passes, 3 if
`dtsim diagnose` does not exist yet, 2 on bad usage.
"""
import argparse
import collections
import concurrent.futures
import glob
import json
import math
import os
import subprocess
import sys
import time

PHASE_TOL = 0.15            # rad, for phase parameters (a relative tolerance is meaningless)
PHASE_KEYS = ("phase",)


def label(effect, element):
    if effect in (None, "none"):
        return "none"
    if not element:
        return effect
    return "%s@%s" % (effect, element if element else "-")


def wrap(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


def normalise_sign(p, amp_key):
    """amp*cos(x+phase) == (-amp)*cos(x+phase+pi): report with amp >= 0."""
    p = dict(p)
    if amp_key in p and "phase" in p and isinstance(p[amp_key], (int, float)) and p[amp_key] < 0:
        p[amp_key] = -p[amp_key]
        p["phase"] = wrap(p["phase"] + math.pi)
    return p


def expected_params(case, factor):
    """Parameters diagnose should report, and the relative tolerance."""
    eff, tp = case["effect"], case["true_params"]
    tol = case["expected"]["param_tolerance"]
    if eff == "spline_clearance":
        return {"backlash": tp["backlash"], "alpha": tp["alpha"]}, tol
    if eff == "mesh_backlash":
        return {"backlash": tp["backlash"]}, tol
    if eff == "mesh_stiffness_variation":
        return {"amplitude": tp["amplitude"], "phase": tp["phase"]}, tol
    if eff == "coulomb_friction":
        return {"torque": tp["torque"] * factor}, tol
    if eff == "missing_compliance":
        return {"k": tp["k"]}, tol
    if eff == "excitation_harmonic":
        return {"freq": tp["freq"], "amp": tp["amp"], "phase": tp["phase"]}, tol
    if eff == "recalibrate":
        return {"c": tp["c"]}, tol          # optional: checked only if diagnose reports it
    return {}, tol


def check_params(case, factor, got):
    want, tol = expected_params(case, factor)
    eff = case["effect"]
    got = dict(got or {})
    if eff == "mesh_stiffness_variation":
        got = normalise_sign(got, "amplitude")
    if eff == "excitation_harmonic":
        got = normalise_sign(got, "amp")
    notes, ok = [], True
    if eff == "missing_compliance" and "k" not in got and "k_tooth" in got:
        got["k"] = got["k_tooth"] * case["true_params"]["teeth"]
        notes.append("k from k_tooth*teeth")
    for key, w in want.items():
        if key not in got or not isinstance(got[key], (int, float)):
            if eff == "recalibrate":
                continue
            notes.append("%s missing" % key)
            ok = False
            continue
        g = float(got[key])
        if key in PHASE_KEYS:
            d = abs(wrap(g - w))
            good = d <= PHASE_TOL
            notes.append("%s %.4g (true %.4g, diff %.3f rad)%s" % (key, g, w, d,
                                                                   "" if good else " FAIL"))
        else:
            rel = abs(g - w) / abs(w) if w else abs(g)
            good = rel <= tol
            notes.append("%s %.4g (true %.4g, %+.1f%%)%s" % (key, g, w, 100 * (g - w) / w
                                                              if w else 0.0, "" if good else
                                                              " FAIL"))
        if not good and not ((case.get("identifiability") or {}).get(key) or {}).get(
                "identifiable", True):
            notes.append("%s not identifiable (gen_cases)" % key)
        ok = ok and good
    return ok, notes


def inside(lo, hi, w, key):
    """truth w in [lo, hi] (None: an open end); a phase modulo 2 pi."""
    lo = -math.inf if lo is None else lo
    hi = math.inf if hi is None else hi
    if key in PHASE_KEYS:
        return any(lo <= w + 2 * math.pi * k <= hi for k in (-2, -1, 0, 1, 2))
    return lo <= w <= hi


def score_intervals(case, factor, hyp, stats):
    """What the record determines: every truth inside its reported interval, every
    not-identifiable parameter flagged, no false "not determined".  Updates stats (counts over
    the cases) and returns (ok, notes); ok is False only for a missed flag or combination."""
    exp = case["expected"]
    want, tol = expected_params(case, factor)
    det = hyp.get("determination") or {}
    nid = set(exp.get("not_identifiable") or [])
    notes, ok = [], True
    got = dict(hyp.get("params") or {})
    for key, w in want.items():
        d = det.get(key)
        if case["effect"] == "missing_compliance" and d is None and "k_tooth" in det:
            d = det["k_tooth"]
        if not isinstance(d, dict) or d.get("method") != "profile":
            if key in nid or case["effect"] != "recalibrate":
                notes.append("%s not profiled" % key)
                stats["not_profiled"] += 1
            continue
        if case["effect"] in ("mesh_stiffness_variation", "excitation_harmonic") and key in ("amp", "amplitude", "phase"):
            amp = got.get("amp", got.get("amplitude"))
            if isinstance(amp, (int, float)) and amp < 0:
                continue        # reported with the other sign: the interval is of that one
        lo, hi = (d.get("interval") or [None, None])[:2]
        if key in nid:
            stats["nid_total"] += 1
            if d.get("determined") is False:
                stats["nid_flagged"] += 1
                notes.append("%s flagged not determined" % key)
            else:
                ok = False
                notes.append("%s NOT flagged (interval [%s, %s])" % (key, lo, hi))
            continue
        stats["det_total"] += 1
        if d.get("determined") is not True:
            stats["false_undetermined"] += 1
            notes.append("%s falsely not determined" % key)
        stats["truth_total"] += 1
        if inside(lo, hi, w, key):
            stats["truth_inside"] += 1
        else:
            notes.append("%s truth %.4g outside [%s, %s]" % (key, w, "%.4g" % lo if lo is not None else "-",
                                                                "%.4g" % hi if hi is not None else "-"))
    cb = exp.get("combination")
    if cb:
        stats["combo_total"] += 1
        hit = [c for c in hyp.get("combinations") or [] if c.get("expr") == cb["expr"]]
        if not hit:
            ok = False
            notes.append("combination %s missing" % cb["expr"])
        else:
            c = hit[0]
            rel = abs(c["value"] - cb["value"]) / abs(cb["value"])
            lo, hi = (c.get("interval") or [None, None])[:2]
            stats["truth_total"] += 1
            ins = inside(lo, hi, cb["value"], cb["expr"])
            stats["truth_inside"] += ins
            good = rel <= cb.get("tolerance", 0.1)
            stats["combo_ok"] += good
            ok = ok and good
            notes.append("%s %.4g (true %.4g, %+.1f%%)%s%s" % (
                cb["expr"], c["value"], cb["value"], 100 * (c["value"] / cb["value"] - 1),
                "" if good else " FAIL", "" if ins else " truth outside its interval"))
    return ok, notes


def score(case, out, stats=None):
    """Return (passed, verdict label, notes)."""
    exp = case["expected"]
    verdict = out.get("verdict") or {}
    v_eff, v_el = verdict.get("effect"), verdict.get("element")
    vlab = label(v_eff, v_el)
    notes = []
    est = (out.get("noise_rms") or {}).get(case.get("most_affected") or "motor_speed")
    true_noise = case["noise_rms"].get(case.get("most_affected") or "motor_speed")
    if isinstance(est, (int, float)) and true_noise:
        notes.append("noise est/true %.2f" % (est / true_noise))
    if exp["effect"] == "none":
        ok = v_eff == "none" and v_el is None
        if not ok:
            notes.insert(0, "false positive")
        return ok, vlab, notes
    if v_eff != exp["effect"]:
        return False, vlab, ["wrong effect"] + notes
    factor = None
    for a in exp["accept"]:
        if a["element"] == v_el:
            factor = a["factor"]
            break
    if factor is None:
        return False, vlab, ["wrong element (expected %s)" % "/".join(
            str(a["element"]) for a in exp["accept"])] + notes
    if v_el != exp["element"]:
        if exp["effect"] == "coulomb_friction":
            notes.append("equivalent element %s (torque x %.4g)" % (v_el, factor))
        else:
            notes.append("element %s accepted" % v_el)
    hyp = None
    for h in out.get("hypotheses") or []:
        if h.get("effect") == v_eff and h.get("element") == v_el:
            hyp = h
            break
    if hyp is None:
        return False, vlab, notes + ["verdict not among hypotheses"]
    ok = True
    if hyp.get("validated") is not True:
        ok = False
        notes.append("not validated")
    nid = set(exp.get("not_identifiable") or [])
    if nid:
        # any value of these fits equally: scored by their flag and the combination instead
        keep = {k: v for k, v in (hyp.get("params") or {}).items() if k not in nid}
        pok, pnotes = check_params(dict(case, true_params={k: v for k, v in case["true_params"].items()
                                                           if k not in nid}), factor, keep) \
            if case["effect"] != "spline_clearance" else (True, [])
    else:
        pok, pnotes = check_params(case, factor, hyp.get("params"))
    ok = ok and pok
    notes += pnotes
    if stats is not None:
        iok, inotes = score_intervals(case, factor, hyp, stats)
        ok = ok and iok
        notes += inotes
    w = case.get("most_affected")
    before = ((out.get("fit_before") or {}).get("nrmse") or {}).get(w)
    after = (hyp.get("nrmse_after") or {}).get(w)
    if isinstance(before, (int, float)) and isinstance(after, (int, float)):
        notes.append("nrmse(%s) %.3g -> %.3g" % (w, before, after))
    return ok, vlab, notes


def run_one(dtsim, cdir, timeout):
    cmd = [dtsim, "diagnose", "nominal.yaml", "--data", "REC.csv", "--validate",
           "REC_validate.csv", "--json", "diagnose.json"]
    jpath = os.path.join(cdir, "diagnose.json")
    if os.path.exists(jpath):
        os.remove(jpath)
    t0 = time.time()
    try:
        r = subprocess.run(cmd, cwd=cdir, capture_output=True, text=True, timeout=timeout)
        rc, err = r.returncode, r.stderr
    except subprocess.TimeoutExpired:
        rc, err = None, "timeout after %g s" % timeout
    return rc, err, time.time() - t0, jpath


def diagnose_missing(dtsim, cdir):
    # without arguments diagnose stops at its usage (exit 2); only a dtsim without the command
    # says "unknown command"
    r = subprocess.run([dtsim, "diagnose"], cwd=cdir, capture_output=True, text=True, timeout=60)
    return r.returncode == 2 and "unknown command" in (r.stderr + r.stdout)


def confusion(rows):
    true_labels = sorted({r["true"] for r in rows})
    verdicts = sorted({r["verdict"] for r in rows})
    counts = collections.Counter((r["true"], r["verdict"]) for r in rows)
    lines = ["| true \\ verdict | " + " | ".join(verdicts) + " |",
             "|---|" + "---|" * len(verdicts)]
    for t in true_labels:
        lines.append("| %s | " % t + " | ".join(str(counts[(t, v)]) if counts[(t, v)] else "."
                                                for v in verdicts) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("casedir")
    ap.add_argument("--dtsim", default=os.path.join(os.path.dirname(os.path.dirname(
        os.path.dirname(os.path.abspath(__file__)))), "build", "dtsim"))
    ap.add_argument("--out", default=None, help="write the markdown report here too")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=1800.0, help="per case, seconds")
    ap.add_argument("--only", default=None, help="run only cases whose name contains this")
    ap.add_argument("--no-run", action="store_true",
                    help="score the diagnose.json already in the case directories")
    ap.add_argument("--strict-element", action="store_true",
                    help="do not accept friction at an inertia equivalent to the true one")
    a = ap.parse_args()
    dtsim = os.path.abspath(a.dtsim)
    if not os.access(dtsim, os.X_OK):
        print("run_cases: %s is not an executable" % dtsim, file=sys.stderr)
        return 2
    paths = sorted(glob.glob(os.path.join(a.casedir, "*", "case.json")))
    cases = []
    for p in paths:
        with open(p) as f:
            c = json.load(f)
        c["_dir"] = os.path.dirname(p)
        if a.strict_element:
            c["expected"]["accept"] = c["expected"]["accept"][:1]
        if a.only is None or a.only in c["case"]:
            cases.append(c)
    if not cases:
        print("run_cases: no case.json under %s (run gen_cases.py first)" % a.casedir,
              file=sys.stderr)
        return 2
    if diagnose_missing(dtsim, cases[0]["_dir"]):
        print("run_cases: `%s diagnose` does not exist yet (exit status 2, 'unknown command');"
              " nothing was scored." % dtsim)
        return 3

    stats = collections.Counter()

    def work(c):
        if a.no_run:
            rc, err, secs, jpath = 0, "", float("nan"), os.path.join(c["_dir"], "diagnose.json")
        else:
            rc, err, secs, jpath = run_one(dtsim, c["_dir"], a.timeout)
        row = {"case": c["case"], "true": label(c["effect"], c["element"]), "seconds": secs,
               "ratio": c["max_ratio"], "noise": c["noise_level"]}
        if rc != 0 or not os.path.exists(jpath):
            last = (err or "").strip().splitlines()
            row.update(passed=False, verdict="(error)",
                       notes=["exit %s: %s" % (rc, last[-1] if last else "no output")])
            return row
        try:
            with open(jpath) as f:
                out = json.load(f)
            ok, vlab, notes = score(c, out, stats)
            ti = out.get("timing") or {}
            row["cpu"] = ti.get("cpu_s", float("nan"))
            row["sims"] = ti.get("simulations", 0)
            if not a.no_run and isinstance(ti.get("total_s"), (int, float)):
                row["seconds"] = secs
            elif isinstance(ti.get("total_s"), (int, float)):
                row["seconds"] = ti["total_s"]
            vh = [h for h in out.get("hypotheses") or [] if h.get("effect") == (out.get("verdict") or {}).get("effect")
                  and h.get("element") == (out.get("verdict") or {}).get("element")]
            row["ident_cpu"] = vh[0].get("identification_cpu_s", float("nan")) if vh else float("nan")
            row["ident_sims"] = vh[0].get("identification_simulations", 0) if vh else 0
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            ok, vlab, notes = False, "(bad json)", [repr(e)]
        row.update(passed=ok, verdict=vlab, notes=notes)
        return row

    t0 = time.time()
    rows = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        for row in ex.map(work, cases):
            print("%-4s %-50s %-40s %7.1fs  %s" % ("ok" if row["passed"] else "FAIL",
                                                   row["case"], row["verdict"], row["seconds"],
                                                   "; ".join(row["notes"])), flush=True)
            rows.append(row)
    wall = time.time() - t0
    npass = sum(r["passed"] for r in rows)
    md = ["## dtsim diagnose on %d concealed-effect cases" % len(rows), "",
          "### Confusion matrix (cases x verdicts)", "", confusion(rows), "",
          "### Per case", "",
          "| case | error/noise | verdict | pass | wall [s] | CPU [s] | simulations | "
          "identification CPU [s] / simulations | notes |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append("| %s | %.2f | %s | %s | %.1f | %.1f | %d | %.1f / %d | %s |" % (
            r["case"], r["ratio"], r["verdict"], "yes" if r["passed"] else "**no**",
            r["seconds"], r.get("cpu", float("nan")), r.get("sims", 0),
            r.get("ident_cpu", float("nan")), r.get("ident_sims", 0),
            "; ".join(r["notes"]).replace("|", "/")))
    times = sorted(r["seconds"] for r in rows)
    cpus = sorted(r.get("cpu", float("nan")) for r in rows)
    icpu = sorted(r["ident_cpu"] for r in rows if isinstance(r.get("ident_cpu"), float)
                  and not math.isnan(r["ident_cpu"]))
    md += ["", "Run time: total %.1f s, per case median %.1f s, max %.1f s (%d job%s); CPU per case "
           "median %.1f s, max %.1f s; of it the verdict's identification (joint refit, profiles) "
           "median %.1f s, max %.1f s."
           % (wall, times[len(times) // 2], times[-1], a.jobs, "" if a.jobs == 1 else "s",
              cpus[len(cpus) // 2], cpus[-1], icpu[len(icpu) // 2] if icpu else float("nan"),
              icpu[-1] if icpu else float("nan")),
           "", "What the record determines (profile-likelihood intervals of the verdict): "
           "%d of %d truths inside their 95 %% interval (%.1f %%); not-identifiable parameters "
           "flagged %d of %d; false \"not determined\" %d of %d; combinations within tolerance "
           "%d of %d; parameters not profiled %d."
           % (stats["truth_inside"], stats["truth_total"],
              100.0 * stats["truth_inside"] / max(1, stats["truth_total"]), stats["nid_flagged"],
              stats["nid_total"], stats["false_undetermined"], stats["det_total"],
              stats["combo_ok"], stats["combo_total"], stats["not_profiled"]),
           "", "%d passed, %d failed" % (npass, len(rows) - npass)]
    text = "\n".join(md) + "\n"
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    print()
    print(text)
    return 0 if npass == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
