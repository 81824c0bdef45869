name: short
description: >
  Bench2Drive-like: every packaged family but LongRoute, routes of 150 to 300 m;
  11 x 19 = 209 test pairs.
scenarios:
  - construction_obstacle
  - accident
  - parked_obstacle
  - parking_cut_in
  - pedestrian_crossing
  - signalized_junction
  - stop_sign
  - emergency_vehicle_behind
  - opposite_vehicle_taking_priority
  - invading_turn
  - dense_traffic
seeds: {train: 60, val: 6, test: 19, probe: 5}
