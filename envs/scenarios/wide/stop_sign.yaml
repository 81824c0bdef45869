name: wide_stop_sign
family: StopSign
description: >
  StopSign over a wider world: the limit, the ego's start pose and distance to the line, and
  the traffic on the other arms.
duration_s: 60
vars:
  limit: {choice: [50, 80, 100, 120]}
speed_limit_kmh: limit
road: {type: junction, control: stop, arm_length: 120}
route: {turn: straight}
ego: {s: {uniform: [10, 60]}, lateral: {uniform: [-0.4, 0.4]}, yaw_deg: {uniform: [-8, 8]}, speed: {uniform: [0, 6]}}
traffic: {spawn_per_minute: {uniform: [4, 10]}, queue: {uniform: [0.5, 1.5]}}
