#!/usr/bin/python3
"""Generate concealed-effect test cases for `dtsim diagnose`.

    /usr/bin/python3 tests/diagnose/gen_cases.py OUTDIR [--seeds 3] [--quick]
                     [--dtsim build/dtsim] [--jobs 2] [--topology a|b]

For every case a TRUE model (the nominal gearbox plus one effect) is simulated with `dtsim run`;
the recorded channels get Gaussian noise at a stated level and the speed channels an encoder
quantisation; the NOMINAL model (without the effect) is what `diagnose` is given.  The size of
the effect is adjusted automatically until the case is *concealed*:

  * the mean of every recorded channel agrees between TRUE and NOMINAL within 2 %, and
  * the RMS of (TRUE - NOMINAL) on the most affected channel (noise-free) is 3 to 15 times
    that channel's noise RMS.

Every case directory holds nominal.yaml (+ load_torque.csv it refers to), REC.csv,
REC_validate.csv, true_model.yaml (for the record; not for diagnose) and case.json.
After sizing, every scored parameter is changed by -10 % and +10 % (noise-free, the others
unchanged); the record must move by delta chi2 >= 9 on both sides (`identifiability` in
case.json).  A spline case whose alpha fails is redrawn with a smaller alpha and re-sized.

Topology a (default) is the gearbox below; topology b (`--topology b`, topology_b.py) is a
transaxle with other sensors, a measured motor torque and a later, 5 kHz recording.
See tests/diagnose/README.md.
"""
import argparse
import concurrent.futures
import copy
import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

SENSORS = ["motor_speed", "load_speed", "shaft_torque"]
SPEED_CHANNELS = ["motor_speed", "load_speed"]
MEAN_TOL = 0.02            # relative mean deviation allowed on every channel
RATIO_MIN, RATIO_MAX = 3.0, 15.0   # concealment window of error RMS / noise RMS
NOISE_LEVELS = [0.002, 0.01]       # noise RMS as a fraction of each channel's fluctuation std


# --------------------------------------------------------------------------- base model
def base_model(t_end, dt_out):
    """The NOMINAL gearbox (8 inertias, 7 bodies: `cpl` is rigid).

    ground -motor_slip- motor -input_shaft- hub1 =sp1= pinion -m1- gear -gear_shaft- hub2
          =sp2= flange -out_shaft- coupling =cpl(rigid)= load -drag- ground
    Motor: 105 N.m - 0.5 N.m.s/rad * speed (a linearised induction-motor characteristic, which
    also damps the first mode) + 30 N.m at 37 Hz, so that the mesh and the splines go through
    torque reversals; load: a band-limited random torque table (mean -60 N.m, std 15 N.m,
    0.5-100 Hz) and a drag damper; the coupling (0.05 kg.m2, a brake disc) is rigidly splined
    to the load.  The drive starts at its mean equilibrium speed (motor 150
    rad/s, load 50 rad/s); modes 51, 419, 618, 1484 Hz (zeta 3, 7, 5, 11 %); mesh frequency
    26 x 150 rad/s = 621 Hz, at the third mode."""
    return {
        "model": "diagnose_gearbox",
        "inertias": {
            "motor": {"J": 0.02},
            "hub1": {"J": 5.0e-4},
            "pinion": {"J": 1.0e-3},
            "gear": {"J": 8.0e-3},
            "hub2": {"J": 2.0e-3},
            "flange": {"J": 3.0e-3},
            "coupling": {"J": 0.05},
            "load": {"J": 0.5},
        },
        "elements": {
            "input_shaft": {"type": "shaft", "from": "motor", "to": "hub1", "k": 1.5e4, "c": 1.0},
            "sp1": {"type": "spline", "from": "hub1", "to": "pinion", "teeth": 24,
                    "k_tooth": 4.0e5, "c": 1.0, "G": "linear"},
            "m1": {"type": "gear_mesh", "from": "pinion", "to": "gear", "r_from": 0.03,
                   "r_to": 0.09, "k": 5.0e7, "c": 1.0e3, "backlash": 0.0, "teeth_from": 26,
                   "stiffness_variation": {"amplitude": 0.0, "phase": 0.0}},
            "gear_shaft": {"type": "shaft", "from": "gear", "to": "hub2", "k": 3.0e4, "c": 1.0},
            "sp2": {"type": "spline", "from": "hub2", "to": "flange", "teeth": 30,
                    "k_tooth": 8.0e5, "c": 2.0, "G": "linear"},
            "out_shaft": {"type": "shaft", "from": "flange", "to": "coupling", "k": 4.0e4,
                          "c": 0.5},
            "cpl": {"type": "spline", "from": "coupling", "to": "load", "teeth": 16,
                    "k_tooth": 5.0e4, "G": "rigid"},
            "drag": {"type": "damper", "from": "load", "to": "ground", "c": 0.6},
            "motor_slip": {"type": "damper", "from": "motor", "to": "ground", "c": 0.5},
        },
        "loads": [
            {"on": "motor", "torque": {"mean": 105.0,
                                       "harmonics": [{"freq": 37.0, "amp": 30.0, "phase": 0.0}]}},
            {"on": "load", "torque": {"table": "load_torque.csv", "column": "load_torque"}},
        ],
        "sensors": {
            "motor_speed": {"quantity": "speed", "of": "motor"},
            "load_speed": {"quantity": "speed", "of": "load"},
            "shaft_torque": {"quantity": "torque", "of": "gear_shaft"},
        },
        "simulation": {"t_end": t_end, "dt_out": dt_out, "rtol": 1.0e-7, "atol": 1.0e-9},
        "initial": {"speed": 150.0, "at": "motor"},
    }


def load_table(rng, t_end, dt=1.0e-3, mean=-60.0, std=15.0, fmin=0.5, fmax=100.0, nsin=60):
    """Band-limited random load torque: nsin sines, random frequencies in [fmin, fmax] Hz and
    random phases, scaled to `std`; sampled every dt (the solver interpolates linearly)."""
    t = np.arange(0.0, t_end + 10 * dt, dt)
    f = rng.uniform(fmin, fmax, nsin)
    ph = rng.uniform(0, 2 * math.pi, nsin)
    a = 1.0 / np.sqrt(1.0 + (f / 10.0) ** 2)          # a gently falling spectrum
    x = (a[None, :] * np.cos(2 * math.pi * t[:, None] * f[None, :] + ph[None, :])).sum(axis=1)
    x = mean + std * x / x.std()
    return t, x


# --------------------------------------------------------------------------- effects
# Each effect: the element diagnose should name, apply(model, scale, p) -> the true parameters,
# params(rng) -> the per-case constants.  The reference size (scale 1) is, for this base model,
# roughly the size that gives error/noise = REF_RATIO at the 1 % noise level; `k` is the
# exponent of error ~ scale^k (measured), used for the first guess and the secant steps.
REF_LEVEL, REF_RATIO = 0.01, 6.5


def _spline_clearance(name, a_ref, k):
    el = ("elements", name)

    def apply(m, s, p):
        e = m["elements"][name]
        a = a_ref * s
        e["G"] = "exact"
        e["backlash"] = float(a)
        e["spacing_errors"] = {"pattern": "linear", "alpha": float(p["alpha"])}
        return {"backlash": float(a), "alpha": float(p["alpha"])}

    def params(rng):
        return {"alpha": float(round(rng.uniform(0.2, 0.4), 4))}
    return {"effect": "spline_clearance", "element": name, "apply": apply, "params": params,
            "k": k, "scale_of": "backlash a [rad] (linear spacing errors alpha fixed)",
            "scored": {"backlash": el + ("backlash",),
                       "alpha": el + ("spacing_errors", "alpha")}}


def _mesh_backlash(b_ref=1.5e-5, mesh="m1", k=1.0):
    def apply(m, s, p):
        b = b_ref * s
        m["elements"][mesh]["backlash"] = float(b)
        return {"backlash": float(b)}
    return {"effect": "mesh_backlash", "element": mesh, "apply": apply, "k": k,
            "params": lambda rng: {}, "scale_of": "backlash b [m] (half-width)",
            "scored": {"backlash": ("elements", mesh, "backlash")}}


def _mesh_stiffness_variation(a_ref=0.47, mesh="m1", k=1.1):
    def apply(m, s, p):
        amp = min(a_ref * s, 0.95)
        m["elements"][mesh]["stiffness_variation"] = {"amplitude": float(amp),
                                                     "phase": float(p["phase"])}
        return {"amplitude": float(amp), "phase": float(p["phase"])}

    def params(rng):
        return {"phase": float(round(rng.uniform(-math.pi, math.pi), 4)), "s_max": 0.95 / a_ref}
    return {"effect": "mesh_stiffness_variation", "element": mesh, "apply": apply, "k": k,
            "params": params, "scale_of": "amplitude (phase fixed)",
            "scored": {"amplitude": ("elements", mesh, "stiffness_variation", "amplitude")}}


def _coulomb_friction(t_ref=0.25, inertia="gear", k=1.0):
    def apply(m, s, p):
        tc = t_ref * s
        m["elements"]["brg"] = {"type": "friction", "from": inertia, "to": "ground",
                                "torque": float(tc)}
        return {"torque": float(tc)}
    return {"effect": "coulomb_friction", "element": inertia, "apply": apply, "k": k,
            "params": lambda rng: {},
            "scale_of": "friction torque T_c [N.m] (%s to ground)" % inertia,
            "scored": {"torque": ("elements", "brg", "torque")}}


def _missing_compliance(k_ref=8.0e5, joint="cpl", k=1.0):
    def apply(m, s, p):
        e = m["elements"][joint]
        kt = k_ref / s / e["teeth"]      # scale = compliance factor
        e["G"] = "linear"
        e["k_tooth"] = float(kt)
        return {"k": float(kt * e["teeth"]), "k_tooth": float(kt), "teeth": e["teeth"]}
    return {"effect": "missing_compliance", "element": joint, "apply": apply, "k": k,
            "params": lambda rng: {},
            "scale_of": "compliance 1/k (k = teeth*k_tooth of the G: linear joint)",
            # k = teeth * k_tooth: a factor on k_tooth is the same factor on k
            "scored": {"k": ("elements", joint, "k_tooth")}}


def _excitation_harmonic(amp_ref=2.0, on="motor", f_base=37.0, ratios=(2.2, 3.8), k=1.0):
    def apply(m, s, p):
        amp = amp_ref * s
        h = {"freq": float(p["freq"]), "amp": float(amp), "phase": float(p["phase"])}
        # a separate load on `on`: the nominal loads are left untouched
        m["loads"].append({"on": on, "torque": {"mean": 0.0, "harmonics": [h]}})
        return dict(h)

    def params(rng):
        r = rng.uniform(*ratios)
        if abs(r - round(r)) < 0.15:      # keep it a clearly non-integer multiple of f_base
            r += 0.3
        return {"freq": float(round(f_base * r, 3)),
                "phase": float(round(rng.uniform(-math.pi, math.pi), 4))}
    return {"effect": "excitation_harmonic", "element": on, "apply": apply, "k": k,
            "params": params, "scale_of": "harmonic amplitude [N.m] (freq, phase fixed)",
            "scored": {"amp": ("loads", -1, "torque", "harmonics", 0, "amp")}}


def _recalibrate(shaft="gear_shaft", f_ref=7.3, k=0.93):
    def apply(m, s, p):
        e = m["elements"][shaft]
        f = 1.0 + (f_ref - 1.0) * s
        c0 = e["c"]
        e["c"] = float(c0 * f)
        return {"element": shaft, "c": float(e["c"]), "c_nominal": float(c0),
                "c_factor": float(f)}
    return {"effect": "recalibrate", "element": None, "apply": apply, "k": k,
            "params": lambda rng: {}, "recal_element": shaft,
            "scale_of": "(damping factor - 1) of %s.c" % shaft,
            "scored": {"c": ("elements", shaft, "c")}}


def _none():
    return {"effect": "none", "element": None, "apply": lambda m, s, p: {}, "k": 1.0,
            "params": lambda rng: {}, "scale_of": None, "scored": {}}


CATALOGUE = [_spline_clearance("sp1", 4.4e-4, 0.8), _spline_clearance("sp2", 9.0e-5, 0.75),
             _mesh_backlash(),
             _mesh_stiffness_variation(), _coulomb_friction(), _missing_compliance(),
             _excitation_harmonic(), _recalibrate(), _none()]


# --------------------------------------------------------------------------- simulation


def inputs_a(seed, t_end):
    """Topology a's input table: the random load torque (load_torque.csv); no recorded input."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 999]))
    tt, x = load_table(rng, t_end)
    text = "time,load_torque\n" + "".join("%.4f,%.6f\n" % (a, b) for a, b in zip(tt, x))
    return {"load_torque.csv": text}, {}


class Topology:
    """One gearbox: its nominal model, the effects placed on it, the recorded channels, the
    input tables and the timing of the recordings.

    make_inputs(seed, t_end) -> ({table file: CSV text}, {REC column: (times, values)}): the
    tables the model reads and the measured inputs that are also written into REC.csv and
    REC_validate.csv (interpolated at the recorded times)."""

    def __init__(self, name, base_model, catalogue, sensors, speed_channels, make_inputs,
                 dt_out, windows, windows_quick, seed_tag=(), true_rtol=None):
        self.name = name
        self.base_model = base_model
        self.catalogue = catalogue
        self.sensors = sensors
        self.speed_channels = speed_channels
        self.make_inputs = make_inputs
        self.dt_out = dt_out
        self.windows = windows            # (t_rec, t_val)
        self.windows_quick = windows_quick
        self.seed_tag = list(seed_tag)     # extra entropy of the per-case streams
        self.true_rtol = true_rtol         # rtol of the TRUE simulations (None: the model's)


TOPOLOGY_A = Topology("a", base_model, CATALOGUE, SENSORS, SPEED_CHANNELS, inputs_a, 1.0e-4,
                      ((0.5, 1.5), (1.5, 2.5)), ((0.5, 1.0), (1.0, 1.5)))


def get_topology(name):
    if name == "a":
        return TOPOLOGY_A
    # topology_b / topology_a1 import this module: make sure they find this copy
    sys.modules.setdefault("gen_cases", sys.modules[__name__])
    sys.path.insert(0, HERE)
    if name == "a1":
        import topology_a1
        return topology_a1.TOPOLOGY_A1
    import topology_b
    return topology_b.TOPOLOGY_B


class Sim:
    def __init__(self, dtsim):
        self.dtsim = dtsim
        self.count = 0
        self.seconds = 0.0
        self.lock = threading.Lock()

    def run(self, model, workdir, tag):
        """Write model to workdir/tag.yaml, simulate, return (times, {sensor: array})."""
        ypath = os.path.join(workdir, tag + ".yaml")
        opath = os.path.join(workdir, tag + ".csv")
        write_yaml(ypath, model)
        t0 = time.time()
        r = subprocess.run([self.dtsim, "run", ypath, "-o", opath], capture_output=True,
                           text=True)
        dt = time.time() - t0
        with self.lock:
            self.count += 1
            self.seconds += dt
        if r.returncode != 0:
            raise RuntimeError("dtsim run %s failed (%d): %s" % (ypath, r.returncode,
                                                                r.stderr.strip()))
        data = np.loadtxt(opath, delimiter=",", skiprows=1)
        with open(opath) as f:
            header = f.readline().strip().split(",")
        os.remove(opath)
        os.remove(ypath)
        return data[:, 0], {h: data[:, i] for i, h in enumerate(header) if i > 0}


def write_yaml(path, model):
    with open(path, "w") as f:
        f.write("# generated by tests/diagnose/gen_cases.py\n")
        yaml.safe_dump(model, f, sort_keys=False, default_flow_style=None, width=100)


# --------------------------------------------------------------------------- cases
# --------------------------------------------------------------------------- cases
class Setup:
    """Timing of the windows and encoder; shared by all cases."""

    def __init__(self, quick, encoder_counts, topo=TOPOLOGY_A):
        self.topo = topo
        self.sensors = topo.sensors
        self.dt_out = topo.dt_out
        self.t_rec, self.t_val = topo.windows_quick if quick else topo.windows
        self.t_end = self.t_val[1]
        self.encoder_counts = encoder_counts
        self.check_equivalence = True
        self.q_speed = 2 * math.pi / encoder_counts / self.dt_out   # rad/s per count/sample

    def window(self, t, win):
        # rows with win[0] <= t < win[1] (the end row of the last window is kept)
        eps = 0.5 * self.dt_out
        last = win[1] >= self.t_end - eps
        return (t >= win[0] - eps) & ((t < win[1] - eps) | (last & (t <= win[1] + eps)))


def noise_sigma(nom_rec, level, setup):
    """Gaussian noise std per channel (level x the nominal channel's fluctuation std in the
    REC window) and the total noise RMS including the encoder quantisation q^2/12."""
    sig, tot = {}, {}
    for c in setup.sensors:
        s = level * float(np.std(nom_rec[c]))
        sig[c] = s
        q = setup.q_speed if c in setup.topo.speed_channels else 0.0
        tot[c] = math.sqrt(s * s + q * q / 12.0)
    return sig, tot


def compare(true_rec, nom_rec, tot):
    """Mean deviation (relative) and error/noise ratio per channel."""
    md, ratio, err = {}, {}, {}
    for c in nom_rec:
        mn = float(np.mean(nom_rec[c]))
        ref = abs(mn) if abs(mn) > 1e-12 else max(float(np.std(nom_rec[c])), 1e-30)
        md[c] = abs(float(np.mean(true_rec[c])) - mn) / ref
        err[c] = float(np.sqrt(np.mean((true_rec[c] - nom_rec[c]) ** 2)))
        ratio[c] = err[c] / tot[c]
    return md, ratio, err


def make_recording(t, chans, sig, setup, rng):
    out = {}
    for c in setup.sensors:
        y = chans[c] + rng.normal(0.0, sig[c], size=chans[c].shape)
        if c in setup.topo.speed_channels:
            y = setup.q_speed * np.round(y / setup.q_speed)
        out[c] = y
    return out


def write_rec(path, t, rec, inputs=None):
    """time, the sensors, then the measured inputs (exact, interpolated at t)."""
    names = list(rec)
    cols = [rec[c] for c in names]
    for c, (ti, xi) in (inputs or {}).items():
        names.append(c)
        cols.append(np.interp(t, ti, xi))
    with open(path, "w") as f:
        f.write("time," + ",".join(names) + "\n")
        for i in range(len(t)):
            f.write("%.10g" % t[i])
            for col in cols:
                f.write(",%.12g" % col[i])
            f.write("\n")


def kinematic_speeds(model):
    """Speed of every inertia relative to initial.at, through shafts, splines and meshes."""
    at = model["initial"].get("at", next(iter(model["inertias"])))
    w = {at: 1.0}
    changed = True
    while changed:
        changed = False
        for e in model["elements"].values():
            if e["type"] not in ("shaft", "spline", "gear_mesh") or e["to"] == "ground":
                continue
            ratio = e["r_from"] / e["r_to"] if e["type"] == "gear_mesh" else 1.0
            a, b = e["from"], e["to"]
            if a in w and b not in w:
                w[b] = w[a] * ratio
                changed = True
            elif b in w and a not in w:
                w[a] = w[b] / ratio
                changed = True
    return w


def rms_diff(ch, ref, mask, sensors):
    return {c: float(np.sqrt(np.mean((ch[c] - ref[c])[mask] ** 2))) for c in sensors}


def delta_chi2(rms, noise_rms, n):
    """sum over channels of N * (rms difference / noise rms)^2."""
    return float(sum(n * (rms[c] / noise_rms[c]) ** 2 for c in rms))


def friction_equivalents(best, eff, setup, sim, cdir, rec_mask, noise_rms, rtol=1e-9):
    """Coulomb friction on a running drive is a constant torque: its location is observable only
    through the torque sensor (upstream or downstream of it).  Simulate the friction at every
    other inertia with the same reflected torque (T_alt = T * w_elem / w_alt) and report the
    noise-normalised difference from the TRUE model (both at a tight rtol, so that solver error
    does not count).  delta_chi2 = sum over channels of N * (rms difference / noise rms)^2; an
    inertia with delta_chi2 < 2 ln N cannot be told apart from the true one by any fit."""
    m0 = copy.deepcopy(best["model"])
    m0["simulation"]["rtol"] = rtol
    t, ref = sim.run(m0, cdir, "_eq_true")
    n = int(rec_mask.sum())
    w = kinematic_speeds(m0)
    el = eff["element"]
    tc = m0["elements"]["brg"]["torque"]
    out = {}
    for alt in m0["inertias"]:
        if alt == el:
            continue
        m = copy.deepcopy(m0)
        m["elements"]["brg"]["from"] = alt
        m["elements"]["brg"]["torque"] = float(tc * w[el] / w[alt])
        _, ch = sim.run(m, cdir, "_eq_" + alt)
        rd = rms_diff(ch, ref, rec_mask, setup.sensors)
        r = {c: rd[c] / noise_rms[c] for c in setup.sensors}
        d2 = delta_chi2(rd, noise_rms, n)
        out[alt] = {"torque_factor": w[el] / w[alt], "error_noise_ratio": r,
                    "delta_chi2": d2, "equivalent": d2 < 2.0 * math.log(n)}
    return out


# --------------------------------------------------------------------------- identifiability
IDENT_FACTORS = (0.9, 1.1)     # each scored parameter is changed by -10 % and +10 %
IDENT_DCHI2 = 9.0              # ... and must move the record by >= 3 sigma: delta chi2 >= 9
AMPLITUDE_MAX = 0.99           # stiffness variation amplitude must stay < 1


def _path_get(m, path):
    for k in path:
        m = m[k]
    return m


def _path_set(m, path, v):
    for k in path[:-1]:
        m = m[k]
    m[path[-1]] = v


def identifiability_runs(best, eff, setup, sim, cdir, rec_mask, rtol=1e-9):
    """Simulate TRUE with each scored parameter x0.9 and x1.1 (noise-free, the others
    unchanged), against TRUE itself, all at a tight rtol so that solver error does not count.
    Returns {param: [{"factor", "rms_diff": {channel: rms}}, ...]}."""
    m0 = copy.deepcopy(best["model"])
    m0["simulation"]["rtol"] = rtol
    _, ref = sim.run(m0, cdir, "_id_true")
    out = {}
    for key, path in eff["scored"].items():
        rows = []
        for f in IDENT_FACTORS:
            m = copy.deepcopy(m0)
            v0 = float(_path_get(m, path))
            v = v0 * f
            if key == "amplitude":
                v = min(v, AMPLITUDE_MAX)
            _path_set(m, path, float(v))
            _, ch = sim.run(m, cdir, "_id_%s" % key)
            rows.append({"factor": v / v0 if v0 else f,
                         "rms_diff": rms_diff(ch, ref, rec_mask, setup.sensors)})
        out[key] = rows
    return out


RIDGE_FACTOR = 1.5


def ridge_runs(best, eff, setup, sim, cdir, rec_mask, rtol=1e-9):
    """A spline clearance moved along a*alpha = const: TRUE with (a x F, alpha / F) and
    (a / F, alpha x F), F = RIDGE_FACTOR, against TRUE (noise-free, tight rtol).  With one flank
    loaded only a*alpha (the spacing of the teeth's engagement angles) is in the record and the
    moves change nothing; with both flanks striking, a itself shows.  {} for other effects."""
    if eff["effect"] != "spline_clearance":
        return {}
    m0 = copy.deepcopy(best["model"])
    m0["simulation"]["rtol"] = rtol
    _, ref = sim.run(m0, cdir, "_ridge_true")
    pa, pal = eff["scored"]["backlash"], eff["scored"]["alpha"]
    rows = []
    for f in (RIDGE_FACTOR, 1.0 / RIDGE_FACTOR):
        m = copy.deepcopy(m0)
        _path_set(m, pa, float(_path_get(m, pa)) * f)
        _path_set(m, pal, float(_path_get(m, pal)) / f)
        _, ch = sim.run(m, cdir, "_ridge")
        rows.append({"backlash_factor": f, "rms_diff": rms_diff(ch, ref, rec_mask, setup.sensors)})
    return {"rows": rows}


def ridge_table(runs, noise_rms, n):
    """dchi2 of the two ridge moves; product_only when both stay below IDENT_DCHI2."""
    if not runs:
        return None
    d2 = [delta_chi2(r["rms_diff"], noise_rms, n) for r in runs["rows"]]
    return {"backlash_factors": [r["backlash_factor"] for r in runs["rows"]], "dchi2": d2,
            "product_only": max(d2) < IDENT_DCHI2}


def identifiability_table(runs, noise_rms, n):
    """dchi2 of each side and whether both reach IDENT_DCHI2."""
    out = {}
    for key, rows in runs.items():
        d2 = [delta_chi2(r["rms_diff"], noise_rms, n) for r in rows]
        out[key] = {"factors": [r["factor"] for r in rows], "dchi2": d2,
                    "identifiable": min(d2) >= IDENT_DCHI2}
    return out


def case_id(eff, level, seed):
    el = eff["element"] or "-"
    return "%s__%s__n%gpct__s%d" % (eff["effect"], el, level * 100, seed)


def size_effect(eff, p, level, target, trial, log, cid):
    """Search the scale of the effect until the case is concealed at the target ratio.
    Returns (best trial, history, concealed)."""
    lo_ok, hi_ok = max(RATIO_MIN + 0.5, target / 1.4), min(RATIO_MAX - 1.0, target * 1.4)
    history = []
    concealed = True
    # log-space secant / bisection on the scale factor until lo_ok <= ratio <= hi_ok
    kexp = eff["k"]
    s_max = p.get("s_max", 1e6)
    s = min(((level / REF_LEVEL) * (target / REF_RATIO)) ** (1.0 / kexp), s_max)
    lo = hi = None            # brackets: (s, ratio) below / above the window
    best = None
    for it in range(14):
        r = trial(s)
        history.append({"scale": s, "ratio": r["rmax"], "mean_dev": max(r["md"].values())})
        ok_mean = max(r["md"].values()) <= MEAN_TOL
        if lo_ok <= r["rmax"] <= hi_ok and ok_mean:
            best = r
            break
        if r["rmax"] < lo_ok and ok_mean:
            lo = (s, r["rmax"])
        else:
            hi = (s, r["rmax"])
        if best is None or abs(math.log(max(r["rmax"], 1e-12) / target)) < \
                abs(math.log(max(best["rmax"], 1e-12) / target)):
            best = r
        # next guess: power law through the two nearest points, else assume ratio ~ s
        pts = [x for x in (lo, hi) if x is not None]
        if lo and hi and lo[1] > 0:
            k = math.log(hi[1] / lo[1]) / math.log(hi[0] / lo[0])
            k = min(max(k, 0.3), 4.0)
            s_new = lo[0] * (target / lo[1]) ** (1.0 / k)
            if not (min(lo[0], hi[0]) < s_new < max(lo[0], hi[0])):
                s_new = math.sqrt(lo[0] * hi[0])
        else:
            x = pts[0]
            if x[1] <= 1e-9:
                s_new = x[0] * 30.0
            else:
                s_new = x[0] * min(max((target / x[1]) ** (1.0 / kexp), 1e-3), 30.0)
        s = min(s_new, s_max)
    else:
        concealed = False
        log("WARNING: %s not concealed after %d trials (best ratio %.2f)"
            % (cid, len(history), best["rmax"]))
    if not (RATIO_MIN <= best["rmax"] <= RATIO_MAX and max(best["md"].values()) <= MEAN_TOL):
        concealed = False
    return best, history, concealed


ALPHA_SHRINK, ALPHA_MIN, ALPHA_TRIES = 0.7, 0.05, 4


def build_case(eff, level, seed, outdir, setup, sim, nominal, log):
    """Generate one case; nominal = per-seed dict with model, load table, simulated channels."""
    topo = setup.topo
    sensors = setup.sensors
    cid = case_id(eff, level, seed)
    cdir = os.path.join(outdir, cid)
    os.makedirs(cdir, exist_ok=True)
    t_start = time.time()
    # deterministic per-case stream: seed, effect index, noise level
    ss = np.random.SeedSequence([seed, topo.catalogue.index(eff), int(round(level * 1e4))]
                                + topo.seed_tag)
    rng_p, rng_n1, rng_n2 = [np.random.default_rng(s) for s in ss.spawn(3)]
    p = eff["params"](rng_p)
    target = float(math.exp(rng_p.uniform(math.log(4.5), math.log(10.0))))
    lo_ok, hi_ok = max(RATIO_MIN + 0.5, target / 1.4), min(RATIO_MAX - 1.0, target * 1.4)
    for fname, text in nominal["tables"].items():
        with open(os.path.join(cdir, fname), "w") as f:
            f.write(text)
    write_yaml(os.path.join(cdir, "nominal.yaml"), nominal["model"])
    t = nominal["t"]
    rec_mask, val_mask = setup.window(t, setup.t_rec), setup.window(t, setup.t_val)
    n_rec = int(rec_mask.sum())
    nom_rec = {c: nominal["chans"][c][rec_mask] for c in sensors}
    nom_val = {c: nominal["chans"][c][val_mask] for c in sensors}
    sig, tot = noise_sigma(nom_rec, level, setup)

    def trial(s):
        m = copy.deepcopy(nominal["model"])
        truep = eff["apply"](m, s, p)
        if topo.true_rtol:
            m["simulation"]["rtol"] = topo.true_rtol
        tt, ch = sim.run(m, cdir, "_trial")
        if len(tt) != len(t) or np.max(np.abs(tt - t)) > 1e-9:
            raise RuntimeError("%s: time grids differ" % cid)
        md, ratio, err = compare({c: ch[c][rec_mask] for c in sensors}, nom_rec, tot)
        return {"s": s, "model": m, "true": truep, "chans": ch, "md": md, "ratio": ratio,
                "err": err, "rmax": max(ratio.values())}

    history = []
    concealed = True
    ident_runs = {}
    redraws = []
    if eff["effect"] == "none":
        best = {"s": 0.0, "model": copy.deepcopy(nominal["model"]), "true": {},
                "chans": nominal["chans"], "md": {c: 0.0 for c in sensors},
                "ratio": {c: 0.0 for c in sensors}, "err": {c: 0.0 for c in sensors},
                "rmax": 0.0}
    else:
        while True:
            best, hist, concealed = size_effect(eff, p, level, target, trial, log, cid)
            history += hist
            # identifiability of every scored parameter (against the expected noise here)
            ident_runs = identifiability_runs(best, eff, setup, sim, cdir, rec_mask)
            idt = identifiability_table(ident_runs, tot, n_rec)
            if eff["effect"] != "spline_clearance" or idt["alpha"]["identifiable"] or \
                    len(redraws) >= ALPHA_TRIES or p["alpha"] <= ALPHA_MIN:
                break
            # only the first teeth touch: alpha has (almost) no effect.  Smaller spacing errors
            # bring more teeth into contact; re-size the backlash for them.
            a_new = float(round(max(ALPHA_MIN, p["alpha"] * ALPHA_SHRINK), 4))
            redraws.append({"alpha": p["alpha"], "backlash": best["true"]["backlash"],
                            "dchi2_alpha": idt["alpha"]["dchi2"], "trials": len(hist)})
            log("%s: alpha %.4g not identifiable (dchi2 %.3g / %.3g): redrawn at %.4g"
                % (cid, p["alpha"], idt["alpha"]["dchi2"][0], idt["alpha"]["dchi2"][1], a_new))
            p["alpha"] = a_new

    # recordings from the accepted TRUE simulation
    ch = best["chans"]
    true_rec = {c: ch[c][rec_mask] for c in sensors}
    true_val = {c: ch[c][val_mask] for c in sensors}
    rec = make_recording(t[rec_mask], true_rec, sig, setup, rng_n1)
    val = make_recording(t[val_mask], true_val, sig, setup, rng_n2)
    write_rec(os.path.join(cdir, "REC.csv"), t[rec_mask], rec, nominal["rec_inputs"])
    write_rec(os.path.join(cdir, "REC_validate.csv"), t[val_mask], val, nominal["rec_inputs"])
    write_yaml(os.path.join(cdir, "true_model.yaml"), best["model"])

    noise_rms = {c: float(np.sqrt(np.mean((rec[c] - true_rec[c]) ** 2))) for c in sensors}
    ratio_meas = {c: best["err"][c] / noise_rms[c] for c in sensors}
    resid_ratio = {c: float(np.sqrt(np.mean((rec[c] - nom_rec[c]) ** 2))) / noise_rms[c]
                   for c in sensors}
    md_v, ratio_v, _ = compare(true_val, nom_val, tot)
    worst = max(sensors, key=lambda c: ratio_meas[c])
    if eff["effect"] != "none" and not (RATIO_MIN <= ratio_meas[worst] <= RATIO_MAX):
        concealed = False
    identifiability = identifiability_table(ident_runs, noise_rms, n_rec)
    identifiable = all(v["identifiable"] for v in identifiability.values())
    ridge = ridge_table(ridge_runs(best, eff, setup, sim, cdir, rec_mask), noise_rms, n_rec)
    # what run_cases.py accepts: (element, factor on the location-dependent parameter)
    accept = [{"element": eff["element"], "factor": 1.0}]
    equivalents = None
    if eff["effect"] == "coulomb_friction" and setup.check_equivalence:
        equivalents = friction_equivalents(best, eff, setup, sim, cdir, rec_mask, noise_rms)
        accept += [{"element": k, "factor": v["torque_factor"]}
                   for k, v in equivalents.items() if v["equivalent"]]
    if eff["effect"] == "recalibrate":
        accept.append({"element": eff["recal_element"], "factor": 1.0})
    expected = {"effect": eff["effect"], "element": eff["element"], "accept": accept,
                "param_tolerance": 0.10 if eff["effect"] in ("spline_clearance",
                                                             "coulomb_friction") else 0.15}
    if ridge and ridge["product_only"]:
        # neither factor is in the record, their product is
        expected["not_identifiable"] = ["backlash", "alpha"]
        expected["combination"] = {"expr": "backlash * alpha", "tolerance": 0.10,
                                   "value": best["true"]["backlash"] * best["true"]["alpha"]}
    info = {
        "case": cid,
        "topology": topo.name,
        "effect": eff["effect"],
        "element": eff["element"],
        "true_params": best["true"],
        "expected": expected,
        "friction_equivalents": equivalents,
        "identifiability": identifiability,
        "identifiable": identifiable,
        "ridge": ridge,
        "true_rtol": topo.true_rtol,
        "alpha_redraws": redraws,
        "scale_of": eff["scale_of"],
        "scale": best["s"],
        "noise_level": level,
        "snr_db": 20 * math.log10(1.0 / level),
        "noise_sigma_gauss": sig,
        "encoder_counts_per_rev": setup.encoder_counts,
        "speed_quantum": setup.q_speed,
        "noise_rms": noise_rms,
        "seed": seed,
        "target_ratio": target,
        "accept_ratio": [lo_ok, hi_ok],
        "mean_dev": best["md"],
        "max_mean_dev": max(best["md"].values()),
        "error_rms": best["err"],
        "error_noise_ratio": ratio_meas,
        "max_ratio": ratio_meas[worst],
        "most_affected": worst if eff["effect"] != "none" else None,
        "residual_noise_ratio": resid_ratio,
        "validate_error_noise_ratio": {c: ratio_v[c] * tot[c] / noise_rms[c] for c in sensors},
        "validate_mean_dev": md_v,
        "concealed": concealed,
        "trials": history,
        "rec_window": list(setup.t_rec),
        "validate_window": list(setup.t_val),
        "dt_out": setup.dt_out,
        "recorded_inputs": list(nominal["rec_inputs"]),
        "files": {"nominal": "nominal.yaml", "data": "REC.csv", "validate": "REC_validate.csv",
                  "true_model": "true_model.yaml", "load_table": next(iter(nominal["tables"]))},
        "gen_seconds": time.time() - t_start,
    }
    with open(os.path.join(cdir, "case.json"), "w") as f:
        json.dump(info, f, indent=1)
    log("%-52s scale %-10.4g ratio %6.2f (%s) mean_dev %.2e  %s%s  %.1fs"
        % (cid, best["s"], ratio_meas[worst], worst, info["max_mean_dev"],
           "ok" if concealed else "NOT CONCEALED",
           "" if identifiable else " NOT IDENTIFIABLE (%s)" % ", ".join(
               k for k, v in identifiability.items() if not v["identifiable"]),
           info["gen_seconds"]))
    return info


def make_nominal(seed, outdir, setup, sim):
    tables, rec_inputs = setup.topo.make_inputs(seed, setup.t_end)
    model = setup.topo.base_model(setup.t_end, setup.dt_out)
    work = os.path.join(outdir, "_nominal_s%d" % seed)
    os.makedirs(work, exist_ok=True)
    for fname, text in tables.items():
        with open(os.path.join(work, fname), "w") as f:
            f.write(text)
    t, ch = sim.run(model, work, "nominal")
    shutil.rmtree(work)
    return {"model": model, "tables": tables, "rec_inputs": rec_inputs, "t": t, "chans": ch}
def fmt_params(d, effect):
    tp = d
    if effect == "spline_clearance":
        return "a = %.3g rad, alpha = %.3g" % (tp["backlash"], tp["alpha"])
    if effect == "mesh_backlash":
        return "b = %.3g m" % tp["backlash"]
    if effect == "mesh_stiffness_variation":
        return "amplitude %.3g, phase %.3g" % (tp["amplitude"], tp["phase"])
    if effect == "coulomb_friction":
        return "T_c = %.3g N.m" % tp["torque"]
    if effect == "missing_compliance":
        return "k = %.3g N.m/rad" % tp["k"]
    if effect == "excitation_harmonic":
        return "%.4g Hz, %.3g N.m, phase %.3g" % (tp["freq"], tp["amp"], tp["phase"])
    if effect == "recalibrate":
        return "%s.c x %.2f" % (tp["element"], tp["c_factor"])
    return "-"


def fmt_ident(i):
    """min(dchi2 at x0.9, x1.1) of each scored parameter; '!' below IDENT_DCHI2; the ridge
    a*alpha = const of a spline clearance (max dchi2 of its two moves)."""
    idt = i.get("identifiability") or {}
    txt = ", ".join("%s %.3g%s" % (k, min(v["dchi2"]), "" if v["identifiable"] else " !")
                    for k, v in idt.items()) or "-"
    rg = i.get("ridge")
    if rg:
        txt += "; ridge %.3g%s" % (max(rg["dchi2"]), " (only a*alpha)" if rg["product_only"] else "")
    return txt


def summary_md(infos, seconds, sim, catalogue=CATALOGUE):
    order = [(e["effect"], e["element"]) for e in catalogue]
    infos = sorted(infos, key=lambda i: (order.index((i["effect"], i["element"])),
                                         i["noise_level"], i["seed"]))
    lines = ["| effect @ element | noise | seed | true effect size | max mean dev | "
             "error/noise (channel) | validate | trials | identifiability (min dchi2) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for i in infos:
        w = i["most_affected"]
        redrawn = len(i.get("alpha_redraws") or [])
        lines.append("| %s @ %s | %g %% | %d | %s | %.1e | %s | %s | %d%s | %s%s |" % (
            i["effect"], i["element"] or "-", 100 * i["noise_level"], i["seed"],
            fmt_params(i["true_params"], i["effect"]), i["max_mean_dev"],
            "%.2f (%s)" % (i["max_ratio"], w) if w else
            "- (record/noise %.2f)" % max(i["residual_noise_ratio"].values()),
            "%.2f" % i["validate_error_noise_ratio"][w] if w else "-", len(i["trials"]),
            "" if i["concealed"] else " NOT CONCEALED", fmt_ident(i),
            " (alpha redrawn %dx)" % redrawn if redrawn else ""))
    lines.append("")
    lines.append("%d cases, %d concealed, %d identifiable; %d dtsim runs (%.1f s of simulation), "
                 "wall time %.1f s"
                 % (len(infos), sum(i["concealed"] for i in infos),
                    sum(i.get("identifiable", True) for i in infos), sim.count, sim.seconds,
                    seconds))
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("outdir")
    ap.add_argument("--seeds", type=int, default=3, help="number of seeds (default 3)")
    ap.add_argument("--quick", action="store_true",
                    help="one seed, the 1%% noise level only, 0.5 s windows")
    ap.add_argument("--dtsim", default=os.path.join(REPO, "build", "dtsim"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--encoder-counts", type=int, default=2 ** 24,
                    help="encoder counts per revolution (default 2^24); the speed quantum is "
                         "2*pi/counts/dt_out")
    ap.add_argument("--no-equivalence", action="store_true",
                    help="skip the friction-location equivalence simulations")
    ap.add_argument("--only", default=None,
                    help="comma-separated effects (or effect@element) to generate")
    ap.add_argument("--topology", default="a", choices=["a", "a1", "b"],
                    help="a: the 8-inertia gearbox (default); a1: the same under a steady drive "
                         "(one flank of each spline loaded, topology_a1.py); b: a transaxle with "
                         "a clutch damper, two meshes and a measured motor torque (topology_b.py)")
    a = ap.parse_args()
    if not os.access(a.dtsim, os.X_OK):
        sys.exit("gen_cases: %s is not an executable (build dtsim or pass --dtsim)" % a.dtsim)
    topo = get_topology(a.topology)
    setup = Setup(a.quick, a.encoder_counts, topo)
    setup.check_equivalence = not a.no_equivalence
    seeds = list(range(1 if a.quick else a.seeds))
    levels = [0.01] if a.quick else NOISE_LEVELS
    cat = topo.catalogue
    if a.only:
        want = a.only.split(",")
        cat = [e for e in topo.catalogue if e["effect"] in want or
               "%s@%s" % (e["effect"], e["element"]) in want]
    os.makedirs(a.outdir, exist_ok=True)
    sim = Sim(os.path.abspath(a.dtsim))
    t0 = time.time()
    lock = threading.Lock()

    def log(msg):
        with lock:
            print(msg, flush=True)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        noms = dict(zip(seeds, ex.map(lambda s: make_nominal(s, a.outdir, setup, sim), seeds)))
        log("nominal simulations: %.1f s" % (time.time() - t0))
        jobs = [(e, lv, s) for s in seeds for lv in levels for e in cat]
        # longest first (the friction cases run 8 extra simulations), so the pool ends together
        jobs.sort(key=lambda j: j[0]["effect"] != "coulomb_friction")
        futs = [ex.submit(build_case, e, lv, s, a.outdir, setup, sim, noms[s], log)
                for (e, lv, s) in jobs]
        infos = [f.result() for f in futs]
    wall = time.time() - t0
    index = {"topology": topo.name, "cases": [i["case"] for i in infos], "wall_seconds": wall,
             "dtsim_runs": sim.count, "dtsim_seconds": sim.seconds,
             "dt_out": setup.dt_out, "rec_window": setup.t_rec, "validate_window": setup.t_val,
             "encoder_counts_per_rev": setup.encoder_counts, "noise_levels": levels,
             "seeds": seeds}
    with open(os.path.join(a.outdir, "cases.json"), "w") as f:
        json.dump(index, f, indent=1)
    md = summary_md(infos, wall, sim, topo.catalogue)
    with open(os.path.join(a.outdir, "cases.md"), "w") as f:
        f.write(md)
    print()
    print(md)
    return 0 if all(i["concealed"] for i in infos) else 1


if __name__ == "__main__":
    sys.exit(main())
