scenario: 961
seed: 1459752960803253659
engine: agent
faults:
  duplicates:
    rate: 0.019
  agent_killed:
    at_s: 22.785
    vehicle: 5
outcome: warning_intrusion
min_separation_m: 1.2754690945606895
drawn:
  id: 961
  seed: 1459752960803253659
  campaign: agent
  engine: agent
  law: vvf
  shape: two_rows
  template: head_on
  vehicles: 5
  spacing_m: 6.47
  speed: 3.99
  duration_s: 99.9
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 56.53
    - -26.36
  - - -56.57
    - 33.77
  faults:
    duplicates:
      rate: 0.019
    agent_killed:
      at_s: 22.785
      vehicle: 5
  formulation: cbf
  changes:
  - - -1
    - swap
    - 16.03
  swap_at_s: 34.1
mission:
  name: agent_00961
  description: 'campaign ''agent'' scenario 961: vvf, two_rows, head_on, faults [''agent_killed'',
    ''duplicates'']'
  vehicles:
  - id: 1
    priority: 5.0
    start:
    - 4.711
    - -9.335
    - 0.0
    start_heading: -25.0
    goal:
    - -66.388
    - 31.209
    - 15.0
  - id: 2
    priority: 4.0
    start:
    - 7.445
    - -3.472
    - 0.0
    start_heading: -25.0
    goal:
    - -63.653
    - 37.073
    - 15.0
  - id: 3
    priority: 3.0
    start:
    - 10.179
    - 2.392
    - 0.0
    start_heading: -25.0
    goal:
    - -60.919
    - 42.937
    - 15.0
  - id: 4
    priority: 2.0
    start:
    - -9.818
    - -2.561
    - 0.0
    start_heading: -25.0
    goal:
    - -51.859
    - 24.435
    - 15.0
  - id: 5
    start:
    - -7.083
    - 3.303
    - 0.0
    start_heading: -25.0
    goal:
    - -49.125
    - 30.298
    - 15.0
  formation:
    shape: custom
    spacing: 6.47
    offsets:
      '1':
      - 8.015
      - -6.47
      - 0.0
      '2':
      - 8.015
      - 0.0
      - 0.0
      '3':
      - 8.015
      - 6.47
      - 0.0
      '4':
      - -8.015
      - -6.47
      - 0.0
      '5':
      - -8.015
      - 0.0
      - 0.0
    changes:
    - at_time: 34.1
      shape: custom
      offsets:
        '1':
        - -8.015
        - -6.47
        - 0.0
        '2':
        - -8.015
        - 0.0
        - 0.0
        '3':
        - -8.015
        - 6.47
        - 0.0
        '4':
        - 8.015
        - -6.47
        - 0.0
        '5':
        - 8.015
        - 0.0
        - 0.0
  route:
    speed: 3.99
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -25.0
    waypoints:
    - pos:
      - 56.53
      - -26.36
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -56.57
      - 33.77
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
  duration: 99.9
  seed: 1887481243
