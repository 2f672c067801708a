# campaigns/default.yaml scenario 4, exported before the wind fix (docs/campaign.md)
scenario: 4
seed: 4767031521859877591
engine: sim
faults:
  wind:
    speed: 2.123
    gust: 0.767
    gust_period_s: 12.074
    direction_deg: 305.7
  dead_neighbour:
    at_s: 35.89
    vehicle: 3
outcome: fence_breach
min_separation_m: 6.659139575636969
drawn:
  id: 4
  seed: 4767031521859877591
  campaign: default
  engine: sim
  law: apf
  shape: wedge
  template: crossing
  vehicles: 7
  spacing_m: 6.98
  speed: 3.49
  duration_s: 89.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -63.53
    - -17.88
  - - 63.53
    - 17.88
  faults:
    wind:
      speed: 2.123
      gust: 0.767
      gust_period_s: 12.074
      direction_deg: 305.7
    dead_neighbour:
      at_s: 35.89
      vehicle: 3
mission:
  name: default_00004
  description: 'campaign ''default'' scenario 4: apf, wedge, crossing, faults [''dead_neighbour'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 7.0
    start:
    - -51.844
    - -14.591
    - 15.0
    start_heading: 15.72
    goal:
    - 75.216
    - 21.169
    - 15.0
  - id: 2
    priority: 6.0
    start:
    - -60.454
    - -9.763
    - 15.0
    start_heading: 15.72
    goal:
    - 66.606
    - 25.997
    - 15.0
  - id: 3
    priority: 5.0
    start:
    - -56.672
    - -23.201
    - 15.0
    start_heading: 15.72
    stalled_at: 35.89
    goal:
    - 70.388
    - 12.559
    - 15.0
  - id: 4
    priority: 4.0
    start:
    - -69.064
    - -4.935
    - 15.0
    start_heading: 15.72
    goal:
    - 57.996
    - 30.825
    - 15.0
  - id: 5
    priority: 3.0
    start:
    - -61.5
    - -31.811
    - 15.0
    start_heading: 15.72
    goal:
    - 65.56
    - 3.949
    - 15.0
  - id: 6
    priority: 2.0
    start:
    - -77.674
    - -0.107
    - 15.0
    start_heading: 15.72
    goal:
    - 49.386
    - 35.653
    - 15.0
  - id: 7
    start:
    - -66.328
    - -40.421
    - 15.0
    start_heading: 15.72
    goal:
    - 60.732
    - -4.661
    - 15.0
  formation:
    spacing: 6.98
  route:
    speed: 3.49
    start:
    - -63.53
    - -17.88
    - 15.0
    start_heading: 15.72
    waypoints:
    - pos:
      - 63.53
      - 17.88
      - 15.0
      acceptance_radius: 3.0
  geofence:
    inclusion:
    - circle:
        center:
        - 0.0
        - 0.0
        radius: 120.0
    max_alt: 40.0
  guidance:
    law: apf
    params:
      d_safe: 1.0
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 89.3
  seed: 227293911
