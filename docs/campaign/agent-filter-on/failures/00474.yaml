scenario: 474
seed: 1284416837102918318
engine: agent
faults:
  gps_noise:
    std_m: 0.334
  packet_loss:
    loss: 0.278
  latency:
    latency_ms: 39.451
    jitter_ms: 83.217
outcome: incomplete
min_separation_m: 4.665548278315211
drawn:
  id: 474
  seed: 1284416837102918318
  campaign: agent
  engine: agent
  law: vvf
  shape: column
  template: route
  vehicles: 7
  spacing_m: 6.84
  speed: 4.47
  duration_s: 77.0
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 34.1
    - -1.15
  - - -21.14
    - -20.03
  - - -19.13
    - 28.65
  - - 14.89
    - -27.08
  faults:
    gps_noise:
      std_m: 0.334
    packet_loss:
      loss: 0.278
    latency:
      latency_ms: 39.451
      jitter_ms: 83.217
  formulation: cbf
mission:
  name: agent_00474
  description: 'campaign ''agent'' scenario 474: vvf, column, route, faults [''gps_noise'',
    ''latency'', ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 7.0
    start:
    - 20.732
    - -0.699
    - 0.0
    start_heading: -1.93
    goal:
    - 35.622
    - -27.779
    - 15.0
  - id: 2
    priority: 6.0
    start:
    - 13.896
    - -0.469
    - 0.0
    start_heading: -1.93
    goal:
    - 28.786
    - -27.549
    - 15.0
  - id: 3
    priority: 5.0
    start:
    - 7.059
    - -0.238
    - 0.0
    start_heading: -1.93
    goal:
    - 21.949
    - -27.318
    - 15.0
  - id: 4
    priority: 4.0
    start:
    - 0.223
    - -0.008
    - 0.0
    start_heading: -1.93
    goal:
    - 15.113
    - -27.088
    - 15.0
  - id: 5
    priority: 3.0
    start:
    - -6.613
    - 0.223
    - 0.0
    start_heading: -1.93
    goal:
    - 8.277
    - -26.857
    - 15.0
  - id: 6
    priority: 2.0
    start:
    - -13.449
    - 0.454
    - 0.0
    start_heading: -1.93
    goal:
    - 1.441
    - -26.626
    - 15.0
  - id: 7
    start:
    - -20.285
    - 0.684
    - 0.0
    start_heading: -1.93
    goal:
    - -5.395
    - -26.396
    - 15.0
  formation:
    shape: column
    spacing: 6.84
  route:
    speed: 4.47
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -1.93
    waypoints:
    - pos:
      - 34.1
      - -1.15
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -21.14
      - -20.03
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -19.13
      - 28.65
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 14.89
      - -27.08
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
    params:
      s1: 10.0
      sm: 30.0
      d_tmax: 5.0
      r_max: 5.0
      b1: 2.0
      b2: 2.0
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 77.0
  seed: 1728895662
