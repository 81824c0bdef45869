name: invading_turn_left
family: InvadingTurn
description: >
  In a right-hand bend, oncoming cars cut over the centre line into the ego lane; a fence
  runs along the ego's right edge, so the room to move away is small (the paper's insight 8).
duration_s: 40
speed_limit_kmh: 50
road: {type: two_way, lanes: 1, segments: [[straight, 60], [arc, 45, -90], [straight, 120]]}
ego: {s: 10}
actors:
  - {kind: fence, s: 30, to: 210, spacing: 4.0, lateral: 6.6, tag: fence}
traffic:
  role: scenario  # CARLA: InvadingActorFlow, role "scenario"
  oncoming: {density: {uniform: [2.0, 4.0]}, speed_factor: 0.6, invading: {uniform: [1.4, 2.4]}}
