name: wide_parked_obstacle
family: ParkedObstacle
description: >
  ParkedObstacle over a wider world: the limit, the ego's start pose, the site, how far the
  parked car stands into the ego lane, whether the warning sign is there, and a fence.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
  site: {uniform: [80, 200]}
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 350]]}
ego: {s: 10, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-10, 10]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: warning_sign, s: site - 10, lateral: -0.8, present: {choice: [0, 1, 1]}, tag: parked_obstacle}
  - {kind: parked_car, s: site, lateral: {uniform: [-1.4, -0.4]}, yaw_deg: {uniform: [-8, 8]}, tag: parked_obstacle}
  - {kind: fence, s: {uniform: [0, 60]}, to: 330, spacing: 4.0, lateral: {choice: [-3.6, 6.6]}, present: {choice: [0, 0, 1]}, tag: fence}
traffic:
  role: scenario  # CARLA's ParkedObstacleTwoWays: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [1.0, 3.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 35, to: site + 25}
zones:
  - {from: site - 30, to: site + 20, timeout_s: 60, name: parked_obstacle}
