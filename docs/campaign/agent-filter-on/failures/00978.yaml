scenario: 978
seed: 3573001189683694590
engine: agent
faults:
  telemetry_freeze:
    at_s: 32.678
    for_s: 1.941
    vehicle: 6
outcome: warning_intrusion
min_separation_m: 2.830130764416043
drawn:
  id: 978
  seed: 3573001189683694590
  campaign: agent
  engine: agent
  law: vvf
  shape: circle
  template: crossing
  vehicles: 8
  spacing_m: 6.91
  speed: 4.21
  duration_s: 77.4
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 56.98
    - -33.3
  - - -56.98
    - 33.3
  faults:
    telemetry_freeze:
      at_s: 32.678
      for_s: 1.941
      vehicle: 6
  formulation: cbf
mission:
  name: agent_00978
  description: 'campaign ''agent'' scenario 978: vvf, circle, crossing, faults [''telemetry_freeze'']'
  vehicles:
  - id: 1
    priority: 8.0
    start:
    - 49.003
    - -28.638
    - 0.0
    start_heading: 149.7
    goal:
    - -64.957
    - 37.962
    - 15.0
  - id: 2
    priority: 7.0
    start:
    - 48.065
    - -35.484
    - 0.0
    start_heading: 149.7
    goal:
    - -65.895
    - 31.116
    - 15.0
  - id: 3
    priority: 6.0
    start:
    - 52.243
    - -40.989
    - 0.0
    start_heading: 149.7
    goal:
    - -61.717
    - 25.611
    - 15.0
  - id: 4
    priority: 5.0
    start:
    - 59.089
    - -41.927
    - 0.0
    start_heading: 149.7
    goal:
    - -54.871
    - 24.673
    - 15.0
  - id: 5
    priority: 4.0
    start:
    - 64.593
    - -37.749
    - 0.0
    start_heading: 149.7
    goal:
    - -49.367
    - 28.851
    - 15.0
  - id: 6
    priority: 3.0
    start:
    - 65.531
    - -30.903
    - 0.0
    start_heading: 149.7
    goal:
    - -48.429
    - 35.697
    - 15.0
  - id: 7
    priority: 2.0
    start:
    - 61.354
    - -25.399
    - 0.0
    start_heading: 149.7
    goal:
    - -52.606
    - 41.201
    - 15.0
  - id: 8
    start:
    - 54.508
    - -24.461
    - 0.0
    start_heading: 149.7
    goal:
    - -59.452
    - 42.139
    - 15.0
  formation:
    shape: circle
    spacing: 6.91
  route:
    speed: 4.21
    start:
    - 56.98
    - -33.3
    - 15.0
    start_heading: 149.7
    waypoints:
    - pos:
      - -56.98
      - 33.3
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
  duration: 77.4
  seed: 1160055806
