# campaigns/default.yaml scenario 19, exported before the wind fix (docs/campaign.md)
scenario: 19
seed: 6930458822983422501
engine: sim
faults:
  wind:
    speed: 3.452
    gust: 0.483
    gust_period_s: 14.285
    direction_deg: 215.1
  dead_neighbour:
    at_s: 36.63
    vehicle: 1
outcome: fence_breach
min_separation_m: 3.4522926174094284
drawn:
  id: 19
  seed: 6930458822983422501
  campaign: default
  engine: sim
  law: vgr
  shape: wedge
  template: crossing
  vehicles: 6
  spacing_m: 4.92
  speed: 3.96
  duration_s: 104.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 32.83
    - 57.26
  - - -32.83
    - -57.26
  faults:
    wind:
      speed: 3.452
      gust: 0.483
      gust_period_s: 14.285
      direction_deg: 215.1
    dead_neighbour:
      at_s: 36.63
      vehicle: 1
mission:
  name: default_00019
  description: 'campaign ''default'' scenario 19: vgr, wedge, crossing, faults [''dead_neighbour'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - 29.061
    - 50.686
    - 15.0
    start_heading: -119.83
    stalled_at: 36.63
    goal:
    - -36.599
    - -63.834
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - 35.776
    - 52.507
    - 15.0
    start_heading: -119.83
    goal:
    - -29.884
    - -62.013
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - 27.24
    - 57.401
    - 15.0
    start_heading: -119.83
    goal:
    - -38.42
    - -57.119
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 42.492
    - 54.328
    - 15.0
    start_heading: -119.83
    goal:
    - -23.168
    - -60.192
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 25.419
    - 64.117
    - 15.0
    start_heading: -119.83
    goal:
    - -40.241
    - -50.403
    - 15.0
  - id: 6
    start:
    - 49.207
    - 56.149
    - 15.0
    start_heading: -119.83
    goal:
    - -16.453
    - -58.371
    - 15.0
  formation:
    spacing: 4.92
  route:
    speed: 3.96
    start:
    - 32.83
    - 57.26
    - 15.0
    start_heading: -119.83
    waypoints:
    - pos:
      - -32.83
      - -57.26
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
    warning_radius: 2.952
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 104.3
  seed: 308679205
