name: wide_signalized_junction
family: SignalizedJunction
description: >
  SignalizedJunction over a wider world: the limit, the ego's start pose and its distance to
  the line (so the phase it arrives in), and the traffic on the other arms.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
speed_limit_kmh: limit
road: {type: junction, control: lights, arm_length: 120}
route: {turn: straight}
ego: {s: {uniform: [10, 60]}, lateral: {uniform: [-0.4, 0.4]}, yaw_deg: {uniform: [-8, 8]}, speed: {uniform: [0, 6]}}
lights: {green_s: 12, yellow_s: 3, all_red_s: 2, offset_s: 0}
traffic: {spawn_per_minute: {uniform: [6, 14]}, queue: {uniform: [0.5, 2.0]}}
