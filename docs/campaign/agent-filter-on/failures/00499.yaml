scenario: 499
seed: 1394328200687791851
engine: agent
faults:
  packet_loss:
    loss: 0.297
  latency:
    latency_ms: 166.602
    jitter_ms: 88.443
outcome: incomplete
min_separation_m: 4.202672115462818
drawn:
  id: 499
  seed: 1394328200687791851
  campaign: agent
  engine: agent
  law: hvk
  shape: line_astern
  template: route
  vehicles: 6
  spacing_m: 5.09
  speed: 4.16
  duration_s: 93.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 11.5
    - -35.94
  - - 19.78
    - 42.13
  faults:
    packet_loss:
      loss: 0.297
    latency:
      latency_ms: 166.602
      jitter_ms: 88.443
  formulation: cbf
mission:
  name: agent_00499
  description: 'campaign ''agent'' scenario 499: hvk, line_astern, route, faults [''latency'',
    ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - 3.941
    - -12.318
    - 0.0
    start_heading: -72.26
    goal:
    - 23.721
    - 29.812
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - 2.39
    - -7.47
    - 0.0
    start_heading: -72.26
    goal:
    - 22.17
    - 34.66
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - 0.839
    - -2.622
    - 0.0
    start_heading: -72.26
    goal:
    - 20.619
    - 39.508
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - -0.712
    - 2.226
    - 0.0
    start_heading: -72.26
    goal:
    - 19.068
    - 44.356
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - -2.263
    - 7.074
    - 0.0
    start_heading: -72.26
    goal:
    - 17.517
    - 49.204
    - 15.0
  - id: 6
    start:
    - -3.815
    - 11.922
    - 0.0
    start_heading: -72.26
    goal:
    - 15.965
    - 54.052
    - 15.0
  formation:
    shape: line_astern
    spacing: 5.09
  route:
    speed: 4.16
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -72.26
    waypoints:
    - pos:
      - 11.5
      - -35.94
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 19.78
      - 42.13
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
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 93.3
  seed: 1850617579
