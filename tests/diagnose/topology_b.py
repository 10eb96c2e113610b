"""Topology b of gen_cases.py (`--topology b`): a transaxle with a measured motor torque.

    ground -motor_loss- motor -clutch_damper- in_hub =sp_in= p1 -m1- g1 =cs_spline(rigid)= p2
          -m2- g2 -out_shaft- out_hub =sp_out= wheel -tyre- vehicle -road- ground

It differs from topology a (tests/diagnose/README.md) in the chain (a soft clutch damper, two
gear stages on a countershaft whose gear and pinion are rigidly splined together, a tyre and a
vehicle inertia), every parameter value and mode frequency, the sensors (two speeds, one of them
on the countershaft, and the output-shaft torque), the input (the motor torque is a measured
`table` load whose column is also written into REC.csv), the timing (5 kHz, the recording starts
at t = 1 s, the model starts 4.5 % below its mean speed with every element untwisted) and the
places of the effects.  The machinery (sizing, concealment, identifiability, recordings) is
gen_cases.py's.
"""
import math

import numpy as np

import gen_cases as g

SENSORS = ["rotor_speed", "countershaft_speed", "output_torque"]
SPEED_CHANNELS = ["rotor_speed", "countershaft_speed"]
DT_OUT = 2.0e-4                      # 5 kHz
INPUT_TABLE, INPUT_COLUMN = "motor_torque.csv", "motor_torque"
F_FIRE = 35.0                        # Hz, the main harmonic of the motor torque (order 1)


def base_model(t_end, dt_out):
    """The NOMINAL transaxle (9 inertias, 8 bodies: `cs_spline` is rigid).

    Mean motor torque 43.5 N.m (table), 33 N.m of it lost in motor_loss; wheel load -40 N.m,
    road damping 2 N.m.s/rad on the vehicle.  Mean speed 220 rad/s at the motor (start 210),
    overall ratio 8.67 (m1 0.025/0.065, m2 0.03/0.10).  Modes 6.8, 30, 105, 985, 1559, 4823 (sp_in)
    and 9258 Hz (sp_out), zeta 8, 9, 18, 3, 4, 2, 0.4 %; the m2 mesh (23 teeth on p2, 84 rad/s) at 308 Hz."""
    return {
        "model": "diagnose_transaxle",
        "inertias": {
            "motor": {"J": 0.06},
            "in_hub": {"J": 4.0e-3},
            "p1": {"J": 1.2e-3},
            "g1": {"J": 9.0e-3},
            "p2": {"J": 1.5e-3},
            "g2": {"J": 0.035},
            "out_hub": {"J": 5.0e-3},
            "wheel": {"J": 0.9},
            "vehicle": {"J": 8.0},
        },
        "elements": {
            "clutch_damper": {"type": "shaft", "from": "motor", "to": "in_hub", "k": 2500.0,
                              "c": 1.5},
            "sp_in": {"type": "spline", "from": "in_hub", "to": "p1", "teeth": 20,
                      "k_tooth": 4.0e4, "c": 0.8, "G": "linear"},
            "m1": {"type": "gear_mesh", "from": "p1", "to": "g1", "r_from": 0.025,
                   "r_to": 0.065, "k": 1.2e8, "c": 800.0},
            "cs_spline": {"type": "spline", "from": "g1", "to": "p2", "teeth": 18,
                          "k_tooth": 2.0e5, "G": "rigid"},
            "m2": {"type": "gear_mesh", "from": "p2", "to": "g2", "r_from": 0.03, "r_to": 0.10,
                   "k": 2.0e8, "c": 1500.0, "backlash": 0.0, "teeth_from": 23,
                   "stiffness_variation": {"amplitude": 0.0, "phase": 0.0}},
            "out_shaft": {"type": "shaft", "from": "g2", "to": "out_hub", "k": 2.5e4, "c": 1.0},
            "sp_out": {"type": "spline", "from": "out_hub", "to": "wheel", "teeth": 28,
                       "k_tooth": 6.0e5, "c": 1.5, "G": "linear"},
            "tyre": {"type": "shaft", "from": "wheel", "to": "vehicle", "k": 8.0e3, "c": 30.0},
            "motor_loss": {"type": "damper", "from": "motor", "to": "ground", "c": 0.15},
            "road": {"type": "damper", "from": "vehicle", "to": "ground", "c": 2.0},
        },
        "loads": [
            {"on": "motor", "torque": {"table": INPUT_TABLE, "column": INPUT_COLUMN}},
            {"on": "wheel", "torque": -40.0},
        ],
        "sensors": {
            "rotor_speed": {"quantity": "speed", "of": "motor"},
            "countershaft_speed": {"quantity": "speed", "of": "p2"},
            "output_torque": {"quantity": "torque", "of": "out_shaft"},
        },
        "simulation": {"t_end": t_end, "dt_out": dt_out, "rtol": 1.0e-7, "atol": 1.0e-9},
        "initial": {"speed": 210.0, "at": "motor"},
    }


def inputs(seed, t_end):
    """The measured motor torque, sampled at 5 kHz: 43.5 N.m + 35 N.m at 35 Hz + 12 N.m at
    70 Hz (phases drawn) + a band-limited random part (std 8 N.m, 1-200 Hz).  Returns the table
    and the same signal as a REC column."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 998]))
    tt, x = g.load_table(rng, t_end, dt=DT_OUT, mean=0.0, std=8.0, fmin=1.0, fmax=200.0)
    ph = rng.uniform(0.0, 2.0 * math.pi, 2)
    x = x + 43.5 + 35.0 * np.cos(2 * math.pi * F_FIRE * tt + ph[0]) \
        + 12.0 * np.cos(2 * math.pi * 2 * F_FIRE * tt + ph[1])
    x = np.round(x, 6)          # the values the table file holds
    text = "time,%s\n" % INPUT_COLUMN + "".join("%.4f,%.6f\n" % (a, b) for a, b in zip(tt, x))
    return {INPUT_TABLE: text}, {INPUT_COLUMN: (tt, x)}


# the reference sizes (scale 1: error/noise about 6.5 at 1 % noise) measured on this model
CATALOGUE = [
    g._spline_clearance("sp_in", 3.0e-4, 0.8),
    g._spline_clearance("sp_out", 1.0e-4, 0.8),
    g._mesh_backlash(5.0e-6, mesh="m2"),
    g._mesh_stiffness_variation(0.3, mesh="m2"),
    g._coulomb_friction(1.0, inertia="wheel"),
    g._missing_compliance(5.0e5, joint="cs_spline"),
    g._excitation_harmonic(10.0, on="wheel", f_base=F_FIRE, ratios=(1.3, 2.7)),
    g._recalibrate("clutch_damper", 3.0),
    g._none(),
]

TOPOLOGY_B = g.Topology("b", base_model, CATALOGUE, SENSORS, SPEED_CHANNELS, inputs, DT_OUT,
                        ((1.0, 2.0), (2.0, 3.0)), ((1.0, 1.5), (1.5, 2.0)), seed_tag=(2,))
