scenario: 592
seed: 7877218340556861080
engine: agent
faults:
  packet_loss:
    loss: 0.28
  latency:
    latency_ms: 194.278
    jitter_ms: 49.433
  telemetry_freeze:
    at_s: 19.661
    for_s: 4.92
    vehicle: 1
outcome: incomplete
min_separation_m: 6.705988460492926
drawn:
  id: 592
  seed: 7877218340556861080
  campaign: agent
  engine: agent
  law: vvf
  shape: line_astern
  template: crossing
  vehicles: 5
  spacing_m: 7.41
  speed: 4.6
  duration_s: 83.6
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 60.93
    - 25.36
  - - -60.93
    - -25.36
  faults:
    packet_loss:
      loss: 0.28
    latency:
      latency_ms: 194.278
      jitter_ms: 49.433
    telemetry_freeze:
      at_s: 19.661
      for_s: 4.92
      vehicle: 1
  formulation: cbf
mission:
  name: agent_00592
  description: 'campaign ''agent'' scenario 592: vvf, line_astern, crossing, faults
    [''latency'', ''packet_loss'', ''telemetry_freeze'']'
  vehicles:
  - id: 1
    priority: 5.0
    start:
    - 47.035
    - 19.577
    - 0.0
    start_heading: -157.4
    goal:
    - -74.825
    - -31.143
    - 15.0
  - id: 2
    priority: 4.0
    start:
    - 53.877
    - 22.424
    - 0.0
    start_heading: -157.4
    goal:
    - -67.983
    - -28.296
    - 15.0
  - id: 3
    priority: 3.0
    start:
    - 60.718
    - 25.272
    - 0.0
    start_heading: -157.4
    goal:
    - -61.142
    - -25.448
    - 15.0
  - id: 4
    priority: 2.0
    start:
    - 67.559
    - 28.119
    - 0.0
    start_heading: -157.4
    goal:
    - -54.301
    - -22.601
    - 15.0
  - id: 5
    start:
    - 74.4
    - 30.966
    - 0.0
    start_heading: -157.4
    goal:
    - -47.46
    - -19.754
    - 15.0
  formation:
    shape: line_astern
    spacing: 7.41
  route:
    speed: 4.6
    start:
    - 60.93
    - 25.36
    - 15.0
    start_heading: -157.4
    waypoints:
    - pos:
      - -60.93
      - -25.36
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
  duration: 83.6
  seed: 1863675544
