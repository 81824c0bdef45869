name: wide_parking_cut_in
family: ParkingCutIn
description: >
  ParkingCutIn over a wider world: the limit, the ego's start pose, where the parked row
  stands, when and how fast the car pulls out (its trigger grows with the limit), and how
  many cars park around it.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
  row: {uniform: [70, 180]}
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 350]]}
ego: {s: 10, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-10, 10]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: parked_car, s: row, lateral: {uniform: [-3.5, -3.0]}, count: 3, spacing: 7.0, present: {choice: [0, 1, 1]}, tag: parked}
  - {kind: parked_car, s: row + 21, lateral: -3.2, behaviour: cut_in, trigger_m: limit * 0.35 - 5, speed: {uniform: [6, 10]}, tag: cut_in}
  - {kind: parked_car, s: row + 28, lateral: {uniform: [-3.5, -3.0]}, count: 3, spacing: 7.0, present: {choice: [0, 1, 1]}, tag: parked}
traffic:
  oncoming: {density: {uniform: [0.5, 2.0]}, speed_factor: 0.7}
