name: wide_accident
family: Accident
description: >
  Accident over a wider world: the limit, the ego's start pose, the site, the crashed cars'
  angles and offsets, whether the warning sign is there, and a fence beside the road.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
  site: {uniform: [80, 200]}
  offset: {uniform: [-0.6, 0.4]}
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 350]]}
ego: {s: 10, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-10, 10]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: warning_sign, s: site - 12, present: {choice: [0, 1, 1]}, tag: accident}
  - {kind: parked_car, s: site, lateral: offset + 0.2, yaw_deg: {uniform: [-35, 35]}, tag: accident}
  - {kind: parked_car, s: site + 8, lateral: offset - 0.3, yaw_deg: {uniform: [-35, 35]}, tag: accident}
  - {kind: fence, s: {uniform: [0, 60]}, to: 330, spacing: 4.0, lateral: {choice: [-3.6, 6.6]}, present: {choice: [0, 0, 1]}, tag: fence}
traffic:
  role: scenario  # CARLA's AccidentTwoWays: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [1.0, 3.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 40, to: site + 35}
zones:
  - {from: site - 35, to: site + 30, timeout_s: 60, name: accident}
