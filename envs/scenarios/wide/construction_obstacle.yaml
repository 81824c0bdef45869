name: wide_construction_obstacle
family: ConstructionObstacle
description: >
  ConstructionObstacle over a wider world: the limit, the ego's start pose, the site, where
  the works stand across the road (mostly in the ego lane, else on the verge or in the
  oncoming lane), their layout, whether sign and cones are there, and a fence beside the road.
duration_s: 70
vars:
  limit: {choice: [50, 80, 100, 120]}
  site: {uniform: [80, 200]}
  shift: {choice: [0.0, 0.0, 0.0, 0.0, -3.5, 4.0]}
  cue: {choice: [0, 1, 1, 1, 1, 2]}  # 0: the sign alone, 1: sign and cones, 2: the cones alone
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 350]]}
ego: {s: 10, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-10, 10]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: warning_sign, s: site, lateral: shift, present: cue * -0.5 + 1, tag: construction}
  - {kind: cone, s: site + 6, count: 6, spacing: {uniform: [2.0, 3.0]}, zigzag: {uniform: [0.2, 0.8]}, lateral: shift, present: cue * 0.5, tag: construction}
  - {kind: fence, s: {uniform: [0, 60]}, to: 330, spacing: 4.0, lateral: 6.6, present: {choice: [0, 0, 1]}, tag: fence}
traffic:
  role: scenario  # CARLA's ConstructionObstacleTwoWays: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [0.6, 2.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 40, to: site + 50}
zones:
  - {from: site - 30, to: site + 45, timeout_s: 60, name: construction}
