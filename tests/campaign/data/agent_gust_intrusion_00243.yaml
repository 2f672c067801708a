scenario: 243
seed: 3475861669551221948
engine: agent
faults:
  wind:
    speed: 3.73
    gust: 1.065
    gust_period_s: 5.984
    direction_deg: 73.5
  packet_loss:
    loss: 0.295
  duplicates:
    rate: 0.06
outcome: warning_intrusion
min_separation_m: 1.5777638290660987
drawn:
  id: 243
  seed: 3475861669551221948
  campaign: agent
  engine: agent
  law: vgr
  shape: line_astern
  template: crossing
  vehicles: 8
  spacing_m: 4.83
  speed: 4.67
  duration_s: 88.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 14.05
    - 64.49
  - - -14.05
    - -64.49
  faults:
    wind:
      speed: 3.73
      gust: 1.065
      gust_period_s: 5.984
      direction_deg: 73.5
    packet_loss:
      loss: 0.295
    duplicates:
      rate: 0.06
  formulation: cbf
  changes: []
  swap_at_s: null
mission:
  name: agent_00243
  description: 'campaign ''agent'' scenario 243: vgr, line_astern, crossing, faults
    [''duplicates'', ''packet_loss'', ''wind'']'
  vehicles:
  - id: 1
    priority: 8.0
    start:
    - 10.402
    - 47.744
    - 0.0
    start_heading: -102.29
    goal:
    - -17.698
    - -81.236
    - 15.0
  - id: 2
    priority: 7.0
    start:
    - 11.43
    - 52.464
    - 0.0
    start_heading: -102.29
    goal:
    - -16.67
    - -76.516
    - 15.0
  - id: 3
    priority: 6.0
    start:
    - 12.458
    - 57.183
    - 0.0
    start_heading: -102.29
    goal:
    - -15.642
    - -71.797
    - 15.0
  - id: 4
    priority: 5.0
    start:
    - 13.486
    - 61.902
    - 0.0
    start_heading: -102.29
    goal:
    - -14.614
    - -67.078
    - 15.0
  - id: 5
    priority: 4.0
    start:
    - 14.514
    - 66.622
    - 0.0
    start_heading: -102.29
    goal:
    - -13.586
    - -62.358
    - 15.0
  - id: 6
    priority: 3.0
    start:
    - 15.543
    - 71.341
    - 0.0
    start_heading: -102.29
    goal:
    - -12.557
    - -57.639
    - 15.0
  - id: 7
    priority: 2.0
    start:
    - 16.571
    - 76.06
    - 0.0
    start_heading: -102.29
    goal:
    - -11.529
    - -52.92
    - 15.0
  - id: 8
    start:
    - 17.599
    - 80.779
    - 0.0
    start_heading: -102.29
    goal:
    - -10.501
    - -48.201
    - 15.0
  formation:
    shape: line_astern
    spacing: 4.83
  route:
    speed: 4.67
    start:
    - 14.05
    - 64.49
    - 15.0
    start_heading: -102.29
    waypoints:
    - pos:
      - -14.05
      - -64.49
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
    warning_radius: 2.898
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 88.3
  seed: 1174351036
