name: long_route
family: LongRoute
description: >
  About 1.35 km of two-way road through two bends that chains a construction site, an
  accident, a pedestrian crossing, a parked obstacle and a parking cut-in (last, so the car
  that cuts in drives off the map instead of queueing behind the parked obstacle).
duration_s: 240
speed_limit_kmh: 50
road:
  type: two_way
  lanes: 1
  segments: [[straight, 400], [arc, 150, 30], [straight, 400], [arc, 150, -30], [straight, 400]]
ego: {s: 10}
vars:
  site: {uniform: [200, 260]}
  crash: {uniform: [480, 540]}
  walk: {uniform: [760, 820]}
  parked: {uniform: [980, 1020]}
  cut: {uniform: [1180, 1230]}
actors:
  - {kind: warning_sign, s: site, tag: construction}
  - {kind: cone, s: site + 6, count: 6, spacing: 2.5, zigzag: 0.6, tag: construction}
  - {kind: warning_sign, s: crash - 12, tag: accident}
  - {kind: parked_car, s: crash, lateral: 0.2, yaw_deg: 25, tag: accident}
  - {kind: pedestrian, s: walk, lateral: -1, cross_m: 11, speed: 1.3, trigger_m: 30, tag: pedestrian}
  - {kind: parked_car, s: cut - 14, lateral: -3.2, count: 2, spacing: 7.0, tag: parked}
  - {kind: parked_car, s: cut, lateral: -3.2, behaviour: cut_in, trigger_m: 20, speed: 6, tag: cut_in}
  - {kind: warning_sign, s: parked - 10, lateral: -0.8, tag: parked_obstacle}
  - {kind: parked_car, s: parked, lateral: -0.9, tag: parked_obstacle}
traffic:
  oncoming: {density: {uniform: [1.5, 3.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 30, to: site + 45}
  - {from: crash - 35, to: crash + 20}
  - {from: parked - 30, to: parked + 20}
zones:
  - {from: site - 25, to: site + 40, timeout_s: 60, name: construction}
  - {from: crash - 30, to: crash + 15, timeout_s: 60, name: accident}
  - {from: parked - 25, to: parked + 15, timeout_s: 60, name: parked_obstacle}
