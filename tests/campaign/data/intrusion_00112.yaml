scenario: 112
seed: 378174258116525935
engine: sim
faults:
  gps_noise:
    std_m: 0.995
  wind:
    speed: 0.756
    gust: 0.466
    gust_period_s: 10.714
    direction_deg: 38.7
outcome: warning_intrusion
min_separation_m: 2.55996679334304
drawn:
  id: 112
  seed: 378174258116525935
  campaign: default
  engine: sim
  law: apf
  shape: circle
  template: route
  vehicles: 4
  spacing_m: 4.3
  speed: 3.75
  duration_s: 69.1
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -52.56
    - 25.58
  - - -38.47
    - -7.27
  - - -54.84
    - 29.26
  faults:
    gps_noise:
      std_m: 0.995
    wind:
      speed: 0.756
      gust: 0.466
      gust_period_s: 10.714
      direction_deg: 38.7
mission:
  name: default_00112
  description: 'campaign ''default'' scenario 112: apf, circle, route, faults [''gps_noise'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 4.0
    start:
    - -2.903
    - 1.413
    - 15.0
    start_heading: 154.05
    goal:
    - -57.743
    - 30.673
    - 15.0
  - id: 2
    priority: 3.0
    start:
    - -1.499
    - -2.652
    - 15.0
    start_heading: 154.05
    goal:
    - -56.339
    - 26.608
    - 15.0
  - id: 3
    priority: 2.0
    start:
    - 2.565
    - -1.249
    - 15.0
    start_heading: 154.05
    goal:
    - -52.275
    - 28.011
    - 15.0
  - id: 4
    start:
    - 1.162
    - 2.816
    - 15.0
    start_heading: 154.05
    goal:
    - -53.678
    - 32.076
    - 15.0
  formation:
    shape: circle
    spacing: 4.3
  route:
    speed: 3.75
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 154.05
    waypoints:
    - pos:
      - -52.56
      - 25.58
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -38.47
      - -7.27
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -54.84
      - 29.26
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
    warning_radius: 2.5799999999999996
    min_separation: 3.44
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 69.1
  seed: 1849393007
