name: signalized_junction
family: SignalizedJunction
description: >
  A four-way junction with traffic lights; the ego arrives on red and must wait for green
  before it goes straight on. Traffic streams in on the other arms.
duration_s: 60
speed_limit_kmh: 50
road: {type: junction, control: lights, arm_length: 80}
route: {turn: straight}
ego: {s: {uniform: [10, 25]}}
lights: {green_s: 12, yellow_s: 3, all_red_s: 2, offset_s: 0}
traffic: {spawn_per_minute: {uniform: [6, 14]}, queue: {uniform: [0.5, 2.0]}}
