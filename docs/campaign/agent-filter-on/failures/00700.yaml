scenario: 700
seed: 7640298311091007474
engine: agent
faults:
  packet_loss:
    loss: 0.056
  telemetry_freeze:
    at_s: 28.458
    for_s: 2.244
    vehicle: 2
outcome: warning_intrusion
min_separation_m: 2.6440764799725613
drawn:
  id: 700
  seed: 7640298311091007474
  campaign: agent
  engine: agent
  law: iapf
  shape: column
  template: route
  vehicles: 6
  spacing_m: 7.64
  speed: 3.46
  duration_s: 74.6
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - -16.06
    - 62.71
  - - -12.23
    - 60.04
  faults:
    packet_loss:
      loss: 0.056
    telemetry_freeze:
      at_s: 28.458
      for_s: 2.244
      vehicle: 2
  formulation: cbf
mission:
  name: agent_00700
  description: 'campaign ''agent'' scenario 700: iapf, column, route, faults [''packet_loss'',
    ''telemetry_freeze'']'
  vehicles:
  - id: 1
    priority: 6.0
    start:
    - -4.781
    - 18.67
    - 0.0
    start_heading: 104.36
    goal:
    - -17.011
    - 78.71
    - 15.0
  - id: 2
    priority: 5.0
    start:
    - -2.886
    - 11.269
    - 0.0
    start_heading: 104.36
    goal:
    - -15.116
    - 71.309
    - 15.0
  - id: 3
    priority: 4.0
    start:
    - -0.991
    - 3.868
    - 0.0
    start_heading: 104.36
    goal:
    - -13.221
    - 63.908
    - 15.0
  - id: 4
    priority: 3.0
    start:
    - 0.905
    - -3.533
    - 0.0
    start_heading: 104.36
    goal:
    - -11.325
    - 56.507
    - 15.0
  - id: 5
    priority: 2.0
    start:
    - 2.8
    - -10.934
    - 0.0
    start_heading: 104.36
    goal:
    - -9.43
    - 49.106
    - 15.0
  - id: 6
    start:
    - 4.696
    - -18.335
    - 0.0
    start_heading: 104.36
    goal:
    - -7.534
    - 41.705
    - 15.0
  formation:
    shape: column
    spacing: 7.64
  route:
    speed: 3.46
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 104.36
    waypoints:
    - pos:
      - -16.06
      - 62.71
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -12.23
      - 60.04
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
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 74.6
  seed: 2056826866
