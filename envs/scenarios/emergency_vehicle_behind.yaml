name: emergency_vehicle_behind
family: EmergencyVehicleBehind
description: >
  An emergency vehicle comes up fast from behind on a two-way road; the ego must make way
  (pull right and slow down) so it can pass.
duration_s: 40
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 320]]}
ego: {s: 100, speed: 8}
actors:
  - {kind: emergency, s: {uniform: [10, 40]}, speed: 14, target_speed: {uniform: [18, 22]}, tag: emergency}
traffic:
  oncoming: {density: {uniform: [0.3, 1.0]}, speed_factor: 0.7}
