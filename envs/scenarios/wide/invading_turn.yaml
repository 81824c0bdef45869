name: wide_invading_turn
family: InvadingTurn
description: >
  InvadingTurn over a wider world: the limit, the ego's start pose, how far the oncoming
  cars cut over the centre line, and the fence on the right, on the left or on both edges.
duration_s: 45
vars:
  limit: {choice: [50, 80, 100, 120]}
  fence: {choice: [0, 0, 1, 2]}  # 0: right edge, 1: both edges, 2: left edge
speed_limit_kmh: limit
road: {type: two_way, lanes: 1, segments: [[straight, 60], [arc, 45, -90], [straight, 120]]}
ego: {s: 10, lateral: {uniform: [-0.4, 0.4]}, yaw_deg: {uniform: [-8, 8]}, speed: {uniform: [0, 8]}}
actors:
  - {kind: fence, s: 30, to: 200, spacing: 4.0, lateral: -2.6, present: fence * -0.5 + 1, tag: fence}
  - {kind: fence, s: 30, to: 200, spacing: 4.0, lateral: 6.6, present: fence * 0.5, tag: fence}
traffic:
  role: scenario  # CARLA's InvadingTurn: InvadingActorFlow, role "scenario"
  oncoming: {density: {uniform: [2.0, 4.0]}, speed_factor: 0.6, invading: {uniform: [1.4, 2.4]}}
