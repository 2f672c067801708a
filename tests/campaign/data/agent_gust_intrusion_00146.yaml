scenario: 146
seed: 376112373032112635
engine: agent
faults:
  wind:
    speed: 3.433
    gust: 0.2
    gust_period_s: 4.553
    direction_deg: 344.8
  packet_loss:
    loss: 0.267
outcome: warning_intrusion
min_separation_m: 2.5512580001477594
drawn:
  id: 146
  seed: 376112373032112635
  campaign: agent
  engine: agent
  law: iapf
  shape: line_astern
  template: route
  vehicles: 5
  spacing_m: 4.66
  speed: 3.0
  duration_s: 111.5
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 39.95
    - -33.95
  - - -60.37
    - 17.22
  faults:
    wind:
      speed: 3.433
      gust: 0.2
      gust_period_s: 4.553
      direction_deg: 344.8
    packet_loss:
      loss: 0.267
  formulation: cbf
  changes: []
  swap_at_s: null
mission:
  name: agent_00146
  description: 'campaign ''agent'' scenario 146: iapf, line_astern, route, faults
    [''packet_loss'', ''wind'']'
  vehicles:
  - id: 1
    priority: 5.0
    start:
    - 7.216
    - -6.132
    - 0.0
    start_heading: -40.36
    goal:
    - -53.154
    - 11.088
    - 15.0
  - id: 2
    priority: 4.0
    start:
    - 3.665
    - -3.115
    - 0.0
    start_heading: -40.36
    goal:
    - -56.705
    - 14.105
    - 15.0
  - id: 3
    priority: 3.0
    start:
    - 0.114
    - -0.097
    - 0.0
    start_heading: -40.36
    goal:
    - -60.256
    - 17.123
    - 15.0
  - id: 4
    priority: 2.0
    start:
    - -3.437
    - 2.921
    - 0.0
    start_heading: -40.36
    goal:
    - -63.807
    - 20.141
    - 15.0
  - id: 5
    start:
    - -6.988
    - 5.938
    - 0.0
    start_heading: -40.36
    goal:
    - -67.358
    - 23.158
    - 15.0
  formation:
    shape: line_astern
    spacing: 4.66
  route:
    speed: 3.0
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -40.36
    waypoints:
    - pos:
      - 39.95
      - -33.95
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -60.37
      - 17.22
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
    warning_radius: 2.796
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 111.5
  seed: 1714770427
