name: parking_cut_in
family: ParkingCutIn
description: >
  A row of cars parked on the right verge; one pulls out into the ego lane when the ego comes
  within its trigger distance.
duration_s: 50
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 250]]}
ego: {s: 10}
vars:
  row: {uniform: [60, 100]}
actors:
  - {kind: parked_car, s: row, lateral: -3.2, count: 3, spacing: 7.0, tag: parked}
  - {kind: parked_car, s: row + 21, lateral: -3.2, behaviour: cut_in, trigger_m: {uniform: [9, 15]}, speed: 9, tag: cut_in}
  - {kind: parked_car, s: row + 28, lateral: -3.2, count: 3, spacing: 7.0, tag: parked}
traffic:
  oncoming: {density: {uniform: [0.5, 2.0]}, speed_factor: 0.7}
