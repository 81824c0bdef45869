name: pedestrian_crossing
family: PedestrianCrossing
description: >
  A pedestrian steps off the right kerb and crosses the road when the ego approaches.
duration_s: 40
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 250]]}
ego: {s: 10}
vars:
  spot: {uniform: [70, 130]}
actors:
  - {kind: pedestrian, s: spot, lateral: -1, cross_m: 11, speed: {uniform: [1.4, 2.0]}, trigger_m: {uniform: [10, 18]}, tag: pedestrian}
traffic:
  oncoming: {density: {uniform: [0.5, 2.0]}, speed_factor: 0.7}
