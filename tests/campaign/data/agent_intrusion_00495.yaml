scenario: 495
seed: 5776886706881771969
engine: agent
faults:
  gps_noise:
    std_m: 0.323
  packet_loss:
    loss: 0.196
outcome: warning_intrusion
min_separation_m: 2.971036268184716
drawn:
  id: 495
  seed: 5776886706881771969
  campaign: agent
  engine: agent
  law: show_apf
  shape: wedge
  template: route
  vehicles: 8
  spacing_m: 6.12
  speed: 2.16
  duration_s: 98.9
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -13.67
    - -22.16
  - - -51.29
    - -4.18
  - - -5.76
    - -43.94
  faults:
    gps_noise:
      std_m: 0.323
    packet_loss:
      loss: 0.196
  formulation: cbf
mission:
  name: agent_00495
  description: 'campaign ''agent'' scenario 495: show_apf, wedge, route, faults [''gps_noise'',
    ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 8.0
    start:
    - -6.483
    - -10.509
    - 0.0
    start_heading: -121.67
    goal:
    - -12.243
    - -54.449
    - 15.0
  - id: 2
    priority: 7.0
    start:
    - 1.939
    - -8.514
    - 0.0
    start_heading: -121.67
    goal:
    - -3.821
    - -52.454
    - 15.0
  - id: 3
    priority: 6.0
    start:
    - -8.478
    - -2.087
    - 0.0
    start_heading: -121.67
    goal:
    - -14.238
    - -46.027
    - 15.0
  - id: 4
    priority: 5.0
    start:
    - 10.361
    - -6.518
    - 0.0
    start_heading: -121.67
    goal:
    - 4.601
    - -50.458
    - 15.0
  - id: 5
    priority: 4.0
    start:
    - -10.474
    - 6.334
    - 0.0
    start_heading: -121.67
    goal:
    - -16.234
    - -37.606
    - 15.0
  - id: 6
    priority: 3.0
    start:
    - 18.782
    - -4.523
    - 0.0
    start_heading: -121.67
    goal:
    - 13.022
    - -48.463
    - 15.0
  - id: 7
    priority: 2.0
    start:
    - -12.47
    - 14.756
    - 0.0
    start_heading: -121.67
    goal:
    - -18.23
    - -29.184
    - 15.0
  - id: 8
    start:
    - 27.204
    - -2.527
    - 0.0
    start_heading: -121.67
    goal:
    - 21.444
    - -46.467
    - 15.0
  formation:
    spacing: 6.12
  route:
    speed: 2.16
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -121.67
    waypoints:
    - pos:
      - -13.67
      - -22.16
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -51.29
      - -4.18
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -5.76
      - -43.94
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
    law: show_apf
  safety:
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 98.9
  seed: 1197291969
