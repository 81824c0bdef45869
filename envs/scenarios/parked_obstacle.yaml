name: parked_obstacle
family: ParkedObstacle
description: >
  A car parked half in the ego lane, hazard triangle behind it; the ego must swerve round it
  through the oncoming lane.
duration_s: 50
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 250]]}
ego: {s: 10}
vars:
  site: {uniform: [80, 150]}
actors:
  - {kind: warning_sign, s: site - 10, lateral: -0.8, tag: parked_obstacle}
  - {kind: parked_car, s: site, lateral: {uniform: [-1.2, -0.6]}, tag: parked_obstacle}
traffic:
  role: scenario  # CARLA: OppositeActorFlow, role "scenario"
  oncoming: {density: {uniform: [1.0, 3.0]}, speed_factor: 0.7}
bypass:
  - {from: site - 30, to: site + 20}
zones:
  - {from: site - 25, to: site + 15, timeout_s: 60, name: parked_obstacle}
