scenario: 896
seed: 5003108890525856972
engine: agent
faults:
  gps_noise:
    std_m: 0.438
  packet_loss:
    loss: 0.298
outcome: incomplete
min_separation_m: 5.913189714580868
drawn:
  id: 896
  seed: 5003108890525856972
  campaign: agent
  engine: agent
  law: apf
  shape: wedge
  template: crossing
  vehicles: 5
  spacing_m: 5.02
  speed: 3.84
  duration_s: 74.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -65.03
    - 11.25
  - - 65.03
    - -11.25
  faults:
    gps_noise:
      std_m: 0.438
    packet_loss:
      loss: 0.298
  formulation: cbf
mission:
  name: agent_00896
  description: 'campaign ''agent'' scenario 896: apf, wedge, crossing, faults [''gps_noise'',
    ''packet_loss'']'
  vehicles:
  - id: 1
    priority: 5.0
    start:
    - -58.905
    - 10.19
    - 0.0
    start_heading: -9.81
    goal:
    - 71.155
    - -12.31
    - 15.0
  - id: 2
    priority: 4.0
    start:
    - -62.996
    - 15.993
    - 0.0
    start_heading: -9.81
    goal:
    - 67.064
    - -6.507
    - 15.0
  - id: 3
    priority: 3.0
    start:
    - -64.707
    - 6.1
    - 0.0
    start_heading: -9.81
    goal:
    - 65.353
    - -16.4
    - 15.0
  - id: 4
    priority: 2.0
    start:
    - -67.087
    - 21.795
    - 0.0
    start_heading: -9.81
    goal:
    - 62.973
    - -0.705
    - 15.0
  - id: 5
    start:
    - -70.509
    - 2.009
    - 0.0
    start_heading: -9.81
    goal:
    - 59.551
    - -20.491
    - 15.0
  formation:
    spacing: 5.02
  route:
    speed: 3.84
    start:
    - -65.03
    - 11.25
    - 15.0
    start_heading: -9.81
    waypoints:
    - pos:
      - 65.03
      - -11.25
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
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 74.3
  seed: 1080325324
