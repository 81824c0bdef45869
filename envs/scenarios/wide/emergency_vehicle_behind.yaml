name: wide_emergency_vehicle_behind
family: EmergencyVehicleBehind
description: >
  EmergencyVehicleBehind over a wider world: the limit, the ego's start pose and speed,
  and the emergency vehicle's gap and speed, both relative to the limit.
duration_s: 45
vars:
  limit: {choice: [50, 80, 100, 120]}
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 450]]}
ego: {s: 120, lateral: {uniform: [-0.5, 0.5]}, yaw_deg: {uniform: [-6, 6]}, speed: {uniform: [5, 12]}}
actors:
  - {kind: emergency, s: {uniform: [10, 60]}, speed: limit * 0.28, target_speed: limit * 0.36, tag: emergency}
traffic:
  oncoming: {density: {uniform: [0.3, 1.0]}, speed_factor: 0.7}
