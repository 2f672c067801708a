# The 1000-scenario fault campaign (docs/campaign.md). `make campaign` runs it twice: filter on
# and filter off (the laws' raw figures). Every field and range is documented in
# companion/campaign/spec.py; unknown fields are errors.
name: default
seed: 2026
scenarios: 1000
engine: sim              # companion.sim.simulate: law + limiter + the mock's dynamics
filter: true             # the missions' safety.filter (needs a build with the safety filter)
laws: [apf, hvk, iapf, show_apf, vgr, vvf]
shapes: [line_abreast, line_astern, wedge, column, circle, grid]
templates: [route, crossing]
vehicles: [3, 8]
duration_s: [60.0, 120.0]
spacing_m: [4.0, 8.0]
speed: [2.0, 5.0]
fence_radius_m: 120.0
faults:                  # probability: share of scenarios that get the fault
  gps_noise: {probability: 0.4, std_m: [0.1, 1.0]}
  wind: {probability: 0.4, speed: [0.5, 4.0], gust: [0.0, 2.0], gust_period_s: [4.0, 15.0]}
  dead_neighbour: {probability: 0.3, at_s: [5.0, 40.0]}
