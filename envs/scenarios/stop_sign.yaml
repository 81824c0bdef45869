name: stop_sign
family: StopSign
description: >
  A four-way stop: the ego must come to a full stop at its line, then cross when the
  junction is clear.
duration_s: 60
speed_limit_kmh: 50
road: {type: junction, control: stop, arm_length: 80}
route: {turn: straight}
ego: {s: {uniform: [10, 25]}}
traffic: {spawn_per_minute: {uniform: [4, 10]}, queue: {uniform: [0.5, 1.5]}}
