name: wide
description: >
  The short suite's eleven families over a wider world (envs/scenarios/wide/, named by their
  packaged stems): every file draws the speed limit from {50, 80, 100, 120} km/h and the
  ego's start pose; each draws more of what the paper's probes perturb (docs/scenarios.md);
  11 x 19 = 209 test pairs.
scenarios:
  - wide/construction_obstacle
  - wide/accident
  - wide/parked_obstacle
  - wide/parking_cut_in
  - wide/pedestrian_crossing
  - wide/signalized_junction
  - wide/stop_sign
  - wide/emergency_vehicle_behind
  - wide/opposite_vehicle_taking_priority
  - wide/invading_turn
  - wide/dense_traffic
seeds: {train: 60, val: 6, test: 19, probe: 5}
