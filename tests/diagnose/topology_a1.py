"""Topology a1 of gen_cases.py (`--topology a1`): topology a's gearbox under a steady drive.

The gearbox, sensors, noise, windows and concealment are topology a's (tests/diagnose/README.md);
only the drive differs: the motor's 37 Hz harmonic is 10 N.m (topology a: 30 N.m) and the random
load torque has a std of 8 N.m (15 N.m), so that the torque in sp1 and sp2 never reverses (sp1
carries 11 to 49 N.m, sp2 33 to 146 N.m in the recorded window of the nominal model).  One flank
of each spline is loaded: a constant offset of the relative angle is not observable from speeds and
torques, so a spline clearance's backlash a and spacing error alpha are not determined one by one;
only the spacing of the teeth's engagement angles, a * alpha, is (`ridge` in case.json: TRUE with
(a x 1.5, alpha / 1.5) and (a / 1.5, alpha x 1.5) gives the same record).  Topology a's drive,
whose torque reverses in both splines so that both flanks strike, is the identifiable counterpart
of the same gearbox.

The splines' teeth are 10 x softer than topology a's (k_tooth 4e4 and 8e4 N.m/rad), so that the
engagement of the teeth shows; the recording starts at t = 1 s (REC [1, 2) s, REC_validate
[2, 3] s): every simulation starts untwisted, and the clearance's take-up at the start (which
depends on a itself) has died out by then (below 1e-4 of the noise from 1 s on, against 0.06 at
0.5 s).  The TRUE simulations run at rtol 1e-9 (the nominal model diagnose gets: 1e-7), so that
the record's solver error is not the one of the fit's simulations.
"""
import copy

import numpy as np

import gen_cases as g

MOTOR_HARMONIC = 10.0   # N.m at 37 Hz (topology a: 30)
LOAD_STD = 8.0          # N.m (topology a: 15)
K_TOOTH = {"sp1": 4.0e4, "sp2": 8.0e4}   # N.m/rad (topology a: 4e5, 8e5)


def base_model(t_end, dt_out):
    m = copy.deepcopy(g.base_model(t_end, dt_out))
    m["model"] = "diagnose_gearbox_steady"
    m["loads"][0]["torque"]["harmonics"][0]["amp"] = MOTOR_HARMONIC
    for sp, k in K_TOOTH.items():
        m["elements"][sp]["k_tooth"] = k
    return m


def inputs(seed, t_end):
    """Topology a's random load torque (load_torque.csv) with a std of 8 N.m."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 999]))
    tt, x = g.load_table(rng, t_end, std=LOAD_STD)
    text = "time,load_torque\n" + "".join("%.4f,%.6f\n" % (a, b) for a, b in zip(tt, x))
    return {"load_torque.csv": text}, {}


# reference sizes (scale 1: error/noise about 6.5 at 1 % noise): a first guess for the sizing
CATALOGUE = [
    g._spline_clearance("sp1", 1.0e-3, 0.8),
    g._spline_clearance("sp2", 1.6e-4, 0.8),
    g._none(),
]

TOPOLOGY_A1 = g.Topology("a1", base_model, CATALOGUE, g.SENSORS, g.SPEED_CHANNELS, inputs, 1.0e-4,
                         ((1.0, 2.0), (2.0, 3.0)), ((1.0, 1.5), (1.5, 2.0)), seed_tag=(11,),
                         true_rtol=1.0e-9)
