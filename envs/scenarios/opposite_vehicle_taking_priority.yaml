name: opposite_vehicle_taking_priority
family: OppositeVehicleTakingPriority
description: >
  The ego has green at a signalised junction, but an emergency vehicle crosses from the
  right against its red light; the ego must let it through.
duration_s: 45
speed_limit_kmh: 50
road: {type: junction, control: lights, arm_length: 95}
route: {turn: straight}
ego: {s: {uniform: [49, 55]}, speed: 8}
lights: {green_s: 12, yellow_s: 3, all_red_s: 2, offset_s: 17}
actors:
  - {kind: emergency, lane: "arm:0", s: {uniform: [23, 29]}, speed: 14, target_speed: 15, tag: emergency}
traffic: {spawn_per_minute: 1, queue: 0.0}
