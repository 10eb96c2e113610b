# dtsim example: two rear-wheel drives side by side, one with an open
# differential and one with a limited-slip differential, pulling away on
# split mu (left wheels on ice, right wheels on asphalt).
#
#   engine --clutch_shaft-- gearbox (1st gear, ideal_gear 3.2) --prop-- pinion
#     [diff: differential, final drive 3.7] hubL/hubR --half shafts-- wheels
#     wheel ~tyre (friction, mu N r)~ vehicle (the car's mass as m r^2 at the wheels)
#
# Each wheel's tyre is a Coulomb friction between the wheel and the vehicle
# inertia: it rolls (stuck) while the torque stays below mu N r and spins
# (slips) above it.  Ice: mu 0.1, asphalt: mu 0.9, N = 3700 N, r = 0.31 m:
# 113.5 N.m and 1021 N.m.  The engine's torque falls with speed (a damper to
# ground on the engine).
#
# open_*: an open differential gives both wheels the same torque, so the
#   asphalt wheel gets only what the ice wheel can take: the ice wheel spins
#   up, the car pulls away on 2 x 113.5 N.m.
# lsd_*: a limited-slip differential (preload 150 N.m, bias ratio 2.5) lets the
#   asphalt wheel take up to the ice wheel's torque plus the locking torque.
model: vehicle_split_mu
inertias:
  open_engine:  {J: 0.25}
  open_gearbox: {J: 0.02}
  open_pinion:  {J: 0.05}
  open_prop_end: {J: 0.08}
  open_hubL:    {J: 0.05}
  open_hubR:    {J: 0.05}
  open_wheelL:  {J: 1.2}
  open_wheelR:  {J: 1.2}
  open_car:     {J: 144}
  lsd_engine:   {J: 0.25}
  lsd_gearbox:  {J: 0.02}
  lsd_pinion:   {J: 0.05}
  lsd_prop_end: {J: 0.08}
  lsd_hubL:     {J: 0.05}
  lsd_hubR:     {J: 0.05}
  lsd_wheelL:   {J: 1.2}
  lsd_wheelR:   {J: 1.2}
  lsd_car:      {J: 144}
elements:
  open_clutch_shaft: {type: shaft, from: open_engine, to: open_gearbox, k: 1.5e3, c: 2}
  open_first_gear:   {type: ideal_gear, from: open_gearbox, to: open_pinion, ratio: 3.2}
  open_prop:         {type: shaft, from: open_pinion, to: open_prop_end, k: 1.0e4, c: 5}
  open_diff:         {type: differential, case: open_prop_end, left: open_hubL, right: open_hubR, ratio: 3.7}
  open_axleL:        {type: shaft, from: open_hubL, to: open_wheelL, k: 6.0e3, c: 8}
  open_axleR:        {type: shaft, from: open_hubR, to: open_wheelR, k: 6.0e3, c: 8}
  open_tyreL:        {type: friction, from: open_wheelL, to: open_car, torque: 113.5}
  open_tyreR:        {type: friction, from: open_wheelR, to: open_car, torque: 1021}
  open_engine_drag:  {type: damper, from: open_engine, to: ground, c: 0.35}
  open_air:          {type: damper, from: open_car, to: ground, c: 3.0}
  lsd_clutch_shaft:  {type: shaft, from: lsd_engine, to: lsd_gearbox, k: 1.5e3, c: 2}
  lsd_first_gear:    {type: ideal_gear, from: lsd_gearbox, to: lsd_pinion, ratio: 3.2}
  lsd_prop:          {type: shaft, from: lsd_pinion, to: lsd_prop_end, k: 1.0e4, c: 5}
  lsd_diff:          {type: differential, case: lsd_prop_end, left: lsd_hubL, right: lsd_hubR, ratio: 3.7,
                      lsd: {preload: 150, bias_ratio: 2.5}}
  lsd_axleL:         {type: shaft, from: lsd_hubL, to: lsd_wheelL, k: 6.0e3, c: 8}
  lsd_axleR:         {type: shaft, from: lsd_hubR, to: lsd_wheelR, k: 6.0e3, c: 8}
  lsd_tyreL:         {type: friction, from: lsd_wheelL, to: lsd_car, torque: 113.5}
  lsd_tyreR:         {type: friction, from: lsd_wheelR, to: lsd_car, torque: 1021}
  lsd_engine_drag:   {type: damper, from: lsd_engine, to: ground, c: 0.35}
  lsd_air:           {type: damper, from: lsd_car, to: ground, c: 3.0}
loads:
  - {on: open_engine, torque: {ramp: {t0: 0.2, duration: 0.3, height: 180}}}
  - {on: lsd_engine, torque: {ramp: {t0: 0.2, duration: 0.3, height: 180}}}
sensors:
  open_engine_speed: {quantity: speed, of: open_engine}
  open_ice_wheel:    {quantity: speed, of: open_wheelL}
  open_asphalt_wheel: {quantity: speed, of: open_wheelR}
  open_car_speed:    {quantity: speed, of: open_car}
  open_ice_torque:   {quantity: torque, of: open_axleL}
  open_asphalt_torque: {quantity: torque, of: open_axleR}
  lsd_engine_speed:  {quantity: speed, of: lsd_engine}
  lsd_ice_wheel:     {quantity: speed, of: lsd_wheelL}
  lsd_asphalt_wheel: {quantity: speed, of: lsd_wheelR}
  lsd_car_speed:     {quantity: speed, of: lsd_car}
  lsd_ice_torque:    {quantity: torque, of: lsd_axleL}
  lsd_asphalt_torque: {quantity: torque, of: lsd_axleR}
  lsd_clutch_mode:   {quantity: mode, of: lsd_diff.lsd}
simulation: {t_end: 3.0, dt_out: 0.01, rtol: 1.0e-7, atol: 1.0e-9}
