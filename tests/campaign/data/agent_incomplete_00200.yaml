scenario: 200
seed: 7942734298443947268
engine: agent
faults:
  packet_loss:
    loss: 0.076
  latency:
    latency_ms: 179.427
    jitter_ms: 86.559
  telemetry_freeze:
    at_s: 11.628
    for_s: 2.444
    vehicle: 6
outcome: incomplete
min_separation_m: 3.0665413879573484
drawn:
  id: 200
  seed: 7942734298443947268
  campaign: agent
  engine: agent
  law: apf
  shape: column
  template: crossing
  vehicles: 6
  spacing_m: 4.33
  speed: 2.75
  duration_s: 93.0
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 13.81
    - -64.54
  - - -13.81
    - 64.54
  faults:
    packet_loss:
      loss: 0.076
    latency:
      latency_ms: 179.427
      jitter_ms: 86.559
    telemetry_freeze:
      at_s: 11.628
      for_s: 2.444
      vehicle: 6
  formulation: cbf
mission:
  name: agent_00200
  description: 'campaign ''agent'' scenario 200: apf, column, crossing, faults [''latency'',
    ''packet_loss'', ''telemetry_freeze'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - 11.516
    - -53.82
    - 0.0
    start_heading: 102.08
    goal:
    - -16.104
    - 75.26
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - 12.422
    - -58.054
    - 0.0
    start_heading: 102.08
    goal:
    - -15.198
    - 71.026
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - 13.328
    - -62.288
    - 0.0
    start_heading: 102.08
    goal:
    - -14.292
    - 66.792
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 14.234
    - -66.523
    - 0.0
    start_heading: 102.08
    goal:
    - -13.386
    - 62.557
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 15.14
    - -70.757
    - 0.0
    start_heading: 102.08
    goal:
    - -12.48
    - 58.323
    - 15.0
  - id: 6
    start:
    - 16.046
    - -74.991
    - 0.0
    start_heading: 102.08
    goal:
    - -11.574
    - 54.089
    - 15.0
  formation:
    shape: column
    spacing: 4.33
  route:
    speed: 2.75
    start:
    - 13.81
    - -64.54
    - 15.0
    start_heading: 102.08
    waypoints:
    - pos:
      - -13.81
      - 64.54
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
