# campaigns/default.yaml scenario 7, exported before the wind fix (docs/campaign.md)
scenario: 7
seed: 5140608127797926299
engine: sim
faults:
  wind:
    speed: 3.643
    gust: 1.851
    gust_period_s: 5.274
    direction_deg: 177.9
  dead_neighbour:
    at_s: 27.004
    vehicle: 6
outcome: fence_breach
min_separation_m: 4.756114892955461
drawn:
  id: 7
  seed: 5140608127797926299
  campaign: default
  engine: sim
  law: vgr
  shape: column
  template: crossing
  vehicles: 6
  spacing_m: 7.02
  speed: 4.96
  duration_s: 60.7
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 49.89
    - 43.21
  - - -49.89
    - -43.21
  faults:
    wind:
      speed: 3.643
      gust: 1.851
      gust_period_s: 5.274
      direction_deg: 177.9
    dead_neighbour:
      at_s: 27.004
      vehicle: 6
mission:
  name: default_00007
  description: 'campaign ''default'' scenario 7: vgr, column, crossing, faults [''dead_neighbour'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - 36.437
    - 31.558
    - 15.0
    start_heading: -139.1
    goal:
    - -63.343
    - -54.862
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - 41.743
    - 36.154
    - 15.0
    start_heading: -139.1
    goal:
    - -58.037
    - -50.266
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - 47.049
    - 40.75
    - 15.0
    start_heading: -139.1
    goal:
    - -52.731
    - -45.67
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 52.356
    - 45.346
    - 15.0
    start_heading: -139.1
    goal:
    - -47.424
    - -41.074
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 57.662
    - 49.942
    - 15.0
    start_heading: -139.1
    goal:
    - -42.118
    - -36.478
    - 15.0
  - id: 6
    start:
    - 62.969
    - 54.537
    - 15.0
    start_heading: -139.1
    stalled_at: 27.004
    goal:
    - -36.811
    - -31.883
    - 15.0
  formation:
    shape: column
    spacing: 7.02
  route:
    speed: 4.96
    start:
    - 49.89
    - 43.21
    - 15.0
    start_heading: -139.1
    waypoints:
    - pos:
      - -49.89
      - -43.21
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
    law: vgr
    params:
      v_min: 1.0
      v_max: 8.0
      delta: 10.0
      inner_ellipse:
      - 8.0
      - 3.0
      outer_ellipse:
      - 40.0
      - 12.0
      k_path: 0.075
      k_h: 0.15
      cross_track_sat: 5.0
      protect_radius: 3.0
      parallel_miss: 3.0
      risk_range: 50.0
      avoid_speed: 2.0
      avoid_vsep: 4.0
      morph_clearance: 2.5
      morph_min_separation: 5.0
      morph_lookahead: 120.0
      morph_behind: 12.0
      morph_lateral_range: 60.0
      morph_lateral_step: 1.0
      morph_long_step: 6.0
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 60.7
  seed: 719427995
