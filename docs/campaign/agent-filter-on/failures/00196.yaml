scenario: 196
seed: 8310860315755819112
engine: agent
faults:
  gps_noise:
    std_m: 0.372
  packet_loss:
    loss: 0.255
outcome: incomplete
min_separation_m: 7.099305881563353
drawn:
  id: 196
  seed: 8310860315755819112
  campaign: agent
  engine: agent
  law: apf
  shape: column
  template: route
  vehicles: 4
  spacing_m: 7.1
  speed: 2.18
  duration_s: 107.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 16.42
    - 25.09
  - - 20.97
    - -29.56
  - - -23.95
    - 3.11
  faults:
    gps_noise:
      std_m: 0.372
    packet_loss:
      loss: 0.255
  formulation: cbf
mission:
  name: agent_00196
  description: 'campaign ''agent'' scenario 196: apf, column, route, faults [''gps_noise'',
    ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 4.0
    start:
    - 5.892
    - 9.002
    - 0.0
    start_heading: 56.8
    goal:
    - -18.058
    - 12.112
    - 15.0
  - id: 2
    priority: 3.0
    start:
    - 2.004
    - 3.062
    - 0.0
    start_heading: 56.8
    goal:
    - -21.946
    - 6.172
    - 15.0
  - id: 3
    priority: 2.0
    start:
    - -1.884
    - -2.879
    - 0.0
    start_heading: 56.8
    goal:
    - -25.834
    - 0.231
    - 15.0
  - id: 4
    start:
    - -5.772
    - -8.82
    - 0.0
    start_heading: 56.8
    goal:
    - -29.722
    - -5.71
    - 15.0
  formation:
    shape: column
    spacing: 7.1
  route:
    speed: 2.18
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 56.8
    waypoints:
    - pos:
      - 16.42
      - 25.09
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 20.97
      - -29.56
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -23.95
      - 3.11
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
      leader_mode: route
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 107.3
  seed: 579088488
