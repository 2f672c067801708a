scenario: 314
seed: 2506746316422435173
engine: agent
faults:
  packet_loss:
    loss: 0.274
  latency:
    latency_ms: 262.513
    jitter_ms: 47.443
outcome: incomplete
min_separation_m: 4.499465079317763
drawn:
  id: 314
  seed: 2506746316422435173
  campaign: agent
  engine: agent
  law: iapf
  shape: line_astern
  template: route
  vehicles: 3
  spacing_m: 4.5
  speed: 4.88
  duration_s: 99.2
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 36.81
    - -11.91
  - - 64.21
    - 12.17
  - - -0.31
    - 34.02
  faults:
    packet_loss:
      loss: 0.274
    latency:
      latency_ms: 262.513
      jitter_ms: 47.443
  formulation: cbf
mission:
  name: agent_00314
  description: 'campaign ''agent'' scenario 314: iapf, line_astern, route, faults
    [''latency'', ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 3.0
    start:
    - 4.514
    - -1.46
    - 0.0
    start_heading: -17.93
    goal:
    - 4.204
    - 32.56
    - 15.0
  - id: 2
    priority: 2.0
    start:
    - 0.232
    - -0.075
    - 0.0
    start_heading: -17.93
    goal:
    - -0.078
    - 33.945
    - 15.0
  - id: 3
    start:
    - -4.049
    - 1.31
    - 0.0
    start_heading: -17.93
    goal:
    - -4.359
    - 35.33
    - 15.0
  formation:
    shape: line_astern
    spacing: 4.5
  route:
    speed: 4.88
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -17.93
    waypoints:
    - pos:
      - 36.81
      - -11.91
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 64.21
      - 12.17
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -0.31
      - 34.02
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
    warning_radius: 2.6999999999999997
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 99.2
  seed: 1415631205
