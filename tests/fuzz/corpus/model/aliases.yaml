base: &b {type: shaft, from: a, to: b, k: 1.0e4, c: 1}
inertias: {a: {J: 1.0, x-note: one}, b: {J: 2.0 kg.m2, speed: 100 rpm}}
elements: {s1: *b, d: {type: damper, from: b, to: ground, c: 0.5}}
loads: [{on: a, torque: [{mean: 1}, {step: {t0: 0.1, height: 2}}, {ramp: {height: 1, duration: 0.1}}, {pulse: {amp: 1, period: 0.01}}, {sine: {amp: 1, freq: 10}}, {table: t.csv, column: tq}]}]
sensors: {w: {quantity: speed, of: b}, r: {quantity: relative_angle, of: s1}, v: {quantity: relative_speed, of: s1}, acc: {quantity: acceleration, of: a}}
simulation: {t_end: 0.1, dt_out: 0.001, rtol: 1e-6, atol: 1e-9, max_step: 1e-3, restart_at_kinks: true}
initial: {speed: 10 rad/s, at: a}
