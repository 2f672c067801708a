# A few short scenarios (`make campaign-short`, and the test suite's campaign tests).
name: short
seed: 7
scenarios: 6
engine: sim
filter: true
laws: [apf, hvk, iapf, show_apf, vgr, vvf]
vehicles: [3, 4]
duration_s: [10.0, 15.0]
speed: [2.0, 4.0]
faults:
  gps_noise: {probability: 0.5, std_m: [0.1, 0.5]}
  wind: {probability: 0.5, speed: [0.5, 2.0], gust: [0.0, 1.0], gust_period_s: [4.0, 8.0]}
  dead_neighbour: {probability: 0.5, at_s: [3.0, 8.0]}
