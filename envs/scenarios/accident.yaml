name: accident
family: Accident
description: >
  Two crashed cars stand across the ego lane behind a warning sign; the ego must pass in the
  oncoming lane when it is clear.
duration_s: 50
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 250]]}
ego: {s: 10}
vars:
  site: {uniform: [90, 140]}
actors:
  - {kind: warning_sign, s: site - 12, tag: accident}
  - {kind: parked_car, s: site, lateral: 0.2, yaw_deg: {uniform: [15, 35]}, tag: accident}
  - {kind: parked_car, s: site + 8, lateral: -0.3, yaw_deg: {uniform: [-30, -10]}, tag: accident}
traffic:
  role: scenario  # CARLA: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [1.0, 3.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 35, to: site + 30}
zones:
  - {from: site - 30, to: site + 25, timeout_s: 60, name: accident}
