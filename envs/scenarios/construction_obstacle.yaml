name: construction_obstacle
family: ConstructionObstacle
description: >
  Cones and a warning sign block the ego lane of a two-way road. The ego must pass in the
  oncoming lane, and only when oncoming traffic leaves a gap.
duration_s: 60
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 250]]}
ego: {s: 10}
vars:
  site: {uniform: [90, 140]}
actors:
  - {kind: warning_sign, s: site, lateral: 0.0, tag: construction}
  - {kind: cone, s: site + 6, count: 6, spacing: 2.5, zigzag: 0.6, tag: construction}
traffic:
  role: scenario  # CARLA: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [0.6, 2.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 30, to: site + 45}
zones:
  - {from: site - 25, to: site + 40, timeout_s: 60, name: construction}
