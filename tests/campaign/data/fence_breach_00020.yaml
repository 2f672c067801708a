# campaigns/default.yaml scenario 20, exported before the wind fix (docs/campaign.md)
scenario: 20
seed: 135082383996421347
engine: sim
faults:
  wind:
    speed: 1.79
    gust: 1.652
    gust_period_s: 11.083
    direction_deg: 315.4
  dead_neighbour:
    at_s: 31.547
    vehicle: 3
outcome: fence_breach
min_separation_m: 4.405900745662583
drawn:
  id: 20
  seed: 135082383996421347
  campaign: default
  engine: sim
  law: iapf
  shape: column
  template: route
  vehicles: 8
  spacing_m: 7.73
  speed: 2.17
  duration_s: 99.4
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -18.51
    - 33.5
  - - 14.77
    - -51.35
  faults:
    wind:
      speed: 1.79
      gust: 1.652
      gust_period_s: 11.083
      direction_deg: 315.4
    dead_neighbour:
      at_s: 31.547
      vehicle: 3
mission:
  name: default_00020
  description: 'campaign ''default'' scenario 20: iapf, column, route, faults [''dead_neighbour'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 8.0
    start:
    - -13.137
    - 23.776
    - 15.0
    start_heading: 118.92
    goal:
    - 1.633
    - -27.574
    - 15.0
  - id: 2
    priority: 7.0
    start:
    - -9.398
    - 17.01
    - 15.0
    start_heading: 118.92
    goal:
    - 5.372
    - -34.34
    - 15.0
  - id: 3
    priority: 6.0
    start:
    - -5.66
    - 10.244
    - 15.0
    start_heading: 118.92
    stalled_at: 31.547
    goal:
    - 9.11
    - -41.106
    - 15.0
  - id: 4
    priority: 5.0
    start:
    - -1.922
    - 3.478
    - 15.0
    start_heading: 118.92
    goal:
    - 12.848
    - -47.872
    - 15.0
  - id: 5
    priority: 4.0
    start:
    - 1.817
    - -3.288
    - 15.0
    start_heading: 118.92
    goal:
    - 16.587
    - -54.638
    - 15.0
  - id: 6
    priority: 3.0
    start:
    - 5.555
    - -10.054
    - 15.0
    start_heading: 118.92
    goal:
    - 20.325
    - -61.404
    - 15.0
  - id: 7
    priority: 2.0
    start:
    - 9.294
    - -16.82
    - 15.0
    start_heading: 118.92
    goal:
    - 24.064
    - -68.17
    - 15.0
  - id: 8
    start:
    - 13.032
    - -23.586
    - 15.0
    start_heading: 118.92
    goal:
    - 27.802
    - -74.936
    - 15.0
  formation:
    shape: column
    spacing: 7.73
  route:
    speed: 2.17
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 118.92
    waypoints:
    - pos:
      - -18.51
      - 33.5
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 14.77
      - -51.35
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
    law: iapf
    params:
      d_safe: 1.0
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 99.4
  seed: 1770325219
