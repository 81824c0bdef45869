name: long
description: Chained routes of about 1.35 km, where NDS means more than the success rate.
scenarios: [long_route]
seeds: {train: 20, val: 3, test: 10, probe: 3}
