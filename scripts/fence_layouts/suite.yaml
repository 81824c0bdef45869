name: fence_layouts
description: >
  InvadingTurn with its fence moved: on the road's left edge, on both edges, and 1 m closer
  to the ego on the right; the packaged family's test seeds.
scenarios:
  - ../../envs/scenarios/invading_turn.yaml
  - invading_turn_left.yaml
  - invading_turn_both.yaml
  - invading_turn_closer.yaml
seeds: {test: 19}
