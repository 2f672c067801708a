scenario: 200
seed: 7942734298443947268
engine: agent
faults:
  gps_noise:
    std_m: 0.102
  wind:
    speed: 1.764
    gust: 1.937
    gust_period_s: 11.711
    direction_deg: 92.3
  dead_neighbour:
    at_s: 26.373
    vehicle: 5
  latency:
    latency_ms: 298.586
    jitter_ms: 31.016
  duplicates:
    rate: 0.011
outcome: warning_intrusion
min_separation_m: 1.2945179849763446
drawn:
  id: 200
  seed: 7942734298443947268
  campaign: agent
  engine: agent
  law: apf
  shape: column
  template: formation_change
  vehicles: 6
  spacing_m: 4.33
  speed: 2.75
  duration_s: 93.0
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -0.83
    - 37.54
  - - 11.71
    - 26.41
  - - -23.65
    - -16.75
  - - 19.39
    - -21.83
  faults:
    gps_noise:
      std_m: 0.102
    wind:
      speed: 1.764
      gust: 1.937
      gust_period_s: 11.711
      direction_deg: 92.3
    dead_neighbour:
      at_s: 26.373
      vehicle: 5
    latency:
      latency_ms: 298.586
      jitter_ms: 31.016
    duplicates:
      rate: 0.011
  formulation: cbf
  changes:
  - - 0
    - grid
    - 4.78
  swap_at_s: null
mission:
  name: agent_00200
  description: 'campaign ''agent'' scenario 200: apf, column, formation_change, faults
    [''dead_neighbour'', ''duplicates'', ''gps_noise'', ''latency'', ''wind'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - -0.242
    - 10.96
    - 0.0
    start_heading: 91.27
    goal:
    - 24.113
    - -19.197
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - -0.147
    - 6.631
    - 0.0
    start_heading: 91.27
    goal:
    - 19.334
    - -19.303
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - -0.051
    - 2.302
    - 0.0
    start_heading: 91.27
    goal:
    - 14.555
    - -19.409
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 0.045
    - -2.027
    - 0.0
    start_heading: 91.27
    goal:
    - 24.219
    - -23.976
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 0.141
    - -6.356
    - 0.0
    start_heading: 91.27
    stalled_at: 26.373
    goal:
    - 19.44
    - -24.082
    - 15.0
  - id: 6
    start:
    - 0.236
    - -10.685
    - 0.0
    start_heading: 91.27
    goal:
    - 14.661
    - -24.188
    - 15.0
  formation:
    shape: column
    spacing: 4.33
    changes:
    - at_waypoint: 0
      shape: grid
      spacing: 4.78
  route:
    speed: 2.75
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 91.27
    waypoints:
    - pos:
      - -0.83
      - 37.54
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 11.71
      - 26.41
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -23.65
      - -16.75
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 19.39
      - -21.83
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
    warning_radius: 2.598
    min_separation: 3.4640000000000004
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 93.0
  seed: 336600324
