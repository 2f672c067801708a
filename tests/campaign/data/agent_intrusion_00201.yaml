scenario: 201
seed: 325605533215631506
engine: agent
faults:
  packet_loss:
    loss: 0.223
  duplicates:
    rate: 0.031
  agent_killed:
    at_s: 27.48
    vehicle: 1
outcome: warning_intrusion
min_separation_m: 2.3914479718376085
drawn:
  id: 201
  seed: 325605533215631506
  campaign: agent
  engine: agent
  law: iapf
  shape: column
  template: route
  vehicles: 6
  spacing_m: 5.75
  speed: 4.69
  duration_s: 101.5
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -28.58
    - -53.42
  - - -39.29
    - -25.02
  - - 17.29
    - 51.21
  faults:
    packet_loss:
      loss: 0.223
    duplicates:
      rate: 0.031
    agent_killed:
      at_s: 27.48
      vehicle: 1
  formulation: cbf
mission:
  name: agent_00201
  description: 'campaign ''agent'' scenario 201: iapf, column, route, faults [''agent_killed'',
    ''duplicates'', ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - -6.892
    - -12.882
    - 0.0
    start_heading: -118.15
    goal:
    - 10.398
    - 38.328
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - -4.179
    - -7.812
    - 0.0
    start_heading: -118.15
    goal:
    - 13.111
    - 43.398
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - -1.467
    - -2.742
    - 0.0
    start_heading: -118.15
    goal:
    - 15.823
    - 48.468
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 1.246
    - 2.328
    - 0.0
    start_heading: -118.15
    goal:
    - 18.536
    - 53.538
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 3.958
    - 7.398
    - 0.0
    start_heading: -118.15
    goal:
    - 21.248
    - 58.608
    - 15.0
  - id: 6
    start:
    - 6.671
    - 12.468
    - 0.0
    start_heading: -118.15
    goal:
    - 23.961
    - 63.678
    - 15.0
  formation:
    shape: column
    spacing: 5.75
  route:
    speed: 4.69
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -118.15
    waypoints:
    - pos:
      - -28.58
      - -53.42
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -39.29
      - -25.02
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 17.29
      - 51.21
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
      leader_mode: route
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 101.5
  seed: 1614293138
