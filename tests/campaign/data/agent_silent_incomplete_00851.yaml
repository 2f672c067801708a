scenario: 851
seed: 4399401048776498440
engine: agent
faults:
  gps_noise:
    std_m: 0.259
  wind:
    speed: 3.865
    gust: 1.944
    gust_period_s: 6.816
    direction_deg: 275.0
  packet_loss:
    loss: 0.273
  telemetry_freeze:
    at_s: 19.722
    for_s: 3.414
    vehicle: 6
  agent_killed:
    at_s: 18.431
    vehicle: 2
outcome: incomplete
min_separation_m: 5.505959448504792
drawn:
  id: 851
  seed: 4399401048776498440
  campaign: agent
  engine: agent
  law: hvk
  shape: wedge
  template: route
  vehicles: 7
  spacing_m: 4.35
  speed: 2.01
  duration_s: 81.0
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -29.67
    - 7.81
  - - -0.43
    - -39.36
  - - 10.72
    - -42.21
  faults:
    gps_noise:
      std_m: 0.259
    wind:
      speed: 3.865
      gust: 1.944
      gust_period_s: 6.816
      direction_deg: 275.0
    packet_loss:
      loss: 0.273
    telemetry_freeze:
      at_s: 19.722
      for_s: 3.414
      vehicle: 6
    agent_killed:
      at_s: 18.431
      vehicle: 2
  formulation: cbf
  changes: []
  swap_at_s: null
mission:
  name: agent_00851
  description: 'campaign ''agent'' scenario 851: hvk, wedge, route, faults [''agent_killed'',
    ''gps_noise'', ''packet_loss'', ''telemetry_freeze'', ''wind'']'
  vehicles:
  - id: 1
    priority: 7.0
    start:
    - -7.309
    - 1.924
    - 0.0
    start_heading: 165.25
    goal:
    - 3.411
    - -40.286
    - 15.0
  - id: 2
    priority: 6.0
    start:
    - -4.209
    - -3.39
    - 0.0
    start_heading: 165.25
    goal:
    - 6.511
    - -45.6
    - 15.0
  - id: 3
    priority: 5.0
    start:
    - -1.995
    - 5.023
    - 0.0
    start_heading: 165.25
    goal:
    - 8.725
    - -37.187
    - 15.0
  - id: 4
    priority: 4.0
    start:
    - -1.11
    - -8.704
    - 0.0
    start_heading: 165.25
    goal:
    - 9.61
    - -50.914
    - 15.0
  - id: 5
    priority: 3.0
    start:
    - 3.319
    - 8.123
    - 0.0
    start_heading: 165.25
    goal:
    - 14.039
    - -34.087
    - 15.0
  - id: 6
    priority: 2.0
    start:
    - 1.989
    - -14.018
    - 0.0
    start_heading: 165.25
    goal:
    - 12.709
    - -56.228
    - 15.0
  - id: 7
    start:
    - 8.633
    - 11.222
    - 0.0
    start_heading: 165.25
    goal:
    - 19.353
    - -30.988
    - 15.0
  formation:
    spacing: 4.35
  route:
    speed: 2.01
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 165.25
    waypoints:
    - pos:
      - -29.67
      - 7.81
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -0.43
      - -39.36
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 10.72
      - -42.21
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
    law: hvk
    params:
      v_min: 1.0
      v_max: 6.0
      min_separation: 3.0
      conflict_radius: 6.0
      climb_speed: 1.5
  safety:
    warning_radius: 2.61
    min_separation: 3.48
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 81.0
  seed: 1624104200
