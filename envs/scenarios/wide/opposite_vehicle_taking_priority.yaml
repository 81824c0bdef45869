name: wide_opposite_vehicle_taking_priority
family: OppositeVehicleTakingPriority
description: >
  OppositeVehicleTakingPriority over a wider world: the limit and the ego's start pose; the
  emergency vehicle runs faster as the limit rises (the ego, allowed more, gets to the
  junction sooner), so that the two still meet there.
duration_s: 45
vars:
  limit: {choice: [50, 80, 100, 120]}
speed_limit_kmh: limit
road: {type: junction, control: lights, arm_length: 95}
route: {turn: straight}
ego: {s: {uniform: [49, 55]}, lateral: {uniform: [-0.4, 0.4]}, yaw_deg: {uniform: [-6, 6]}, speed: 8}
lights: {green_s: 12, yellow_s: 3, all_red_s: 2, offset_s: 17}
actors:
  - {kind: emergency, lane: "arm:0", s: {uniform: [23, 29]}, speed: limit * 0.1 + 9, target_speed: limit * 0.1 + 10, tag: emergency}
traffic: {spawn_per_minute: 1, queue: 0.0}
