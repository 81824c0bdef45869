name: wide_dense_traffic
family: DenseTraffic
description: >
  DenseTraffic over a wider world: the limit, the ego's start pose and speed, and the
  density and pace of the traffic.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
speed_limit_kmh: limit
road: {type: one_way, lanes: 3, segments: [[straight, 400]]}
route: {lane: 1}
ego: {s: 20, lateral: {uniform: [-0.4, 0.4]}, yaw_deg: {uniform: [-6, 6]}, speed: {uniform: [5, 15]}}
traffic:
  lanes: {density: {uniform: [2.0, 6.0]}, speed_factor: {uniform: [0.5, 0.9]}}
