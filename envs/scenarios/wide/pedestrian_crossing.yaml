name: wide_pedestrian_crossing
family: PedestrianCrossing
description: >
  PedestrianCrossing over a wider world: the limit, the ego's start pose, the spot, the side
  the pedestrian comes from, their pace, and a trigger that grows with the limit so that a
  driver who brakes in time can stop.
duration_s: 50
vars:
  limit: {choice: [50, 80, 100, 120]}
  spot: {uniform: [90, 220]}
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 350]]}
ego: {s: 10, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-10, 10]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: pedestrian, s: spot, lateral: {choice: [-1, 1]}, cross_m: 11, speed: {uniform: [1.2, 2.2]}, trigger_m: limit * 0.5 - 10, tag: pedestrian}
traffic:
  oncoming: {density: {uniform: [0.5, 2.0]}, speed_factor: 0.7}
