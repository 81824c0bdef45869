name: dense_traffic
family: DenseTraffic
description: >
  A three-lane one-way road full of IDM/MOBIL traffic that changes lanes around the ego.
duration_s: 40
speed_limit_kmh: 80
road: {type: one_way, lanes: 3, segments: [[straight, 300]]}
route: {lane: 1}
ego: {s: 20, speed: 10}
traffic:
  lanes: {density: {uniform: [3.0, 6.0]}, speed_factor: {uniform: [0.5, 0.8]}}
