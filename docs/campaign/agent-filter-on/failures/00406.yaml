scenario: 406
seed: 2859157472894447196
engine: agent
faults:
  packet_loss:
    loss: 0.279
outcome: incomplete
min_separation_m: 4.2405435174054436
drawn:
  id: 406
  seed: 2859157472894447196
  campaign: agent
  engine: agent
  law: hvk
  shape: column
  template: route
  vehicles: 5
  spacing_m: 4.69
  speed: 2.7
  duration_s: 63.3
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 26.38
    - 18.66
  - - -10.44
    - 17.04
  - - 22.79
    - 14.05
  faults:
    packet_loss:
      loss: 0.279
  formulation: cbf
mission:
  name: agent_00406
  description: 'campaign ''agent'' scenario 406: hvk, column, route, faults [''packet_loss'']'
  vehicles:
  - id: 1
    priority: 5.0
    start:
    - 7.768
    - 5.495
    - 0.0
    start_heading: 35.27
    goal:
    - 30.558
    - 19.545
    - 15.0
  - id: 2
    priority: 4.0
    start:
    - 3.939
    - 2.786
    - 0.0
    start_heading: 35.27
    goal:
    - 26.729
    - 16.836
    - 15.0
  - id: 3
    priority: 3.0
    start:
    - 0.11
    - 0.078
    - 0.0
    start_heading: 35.27
    goal:
    - 22.9
    - 14.128
    - 15.0
  - id: 4
    priority: 2.0
    start:
    - -3.719
    - -2.63
    - 0.0
    start_heading: 35.27
    goal:
    - 19.071
    - 11.42
    - 15.0
  - id: 5
    start:
    - -7.548
    - -5.339
    - 0.0
    start_heading: 35.27
    goal:
    - 15.242
    - 8.711
    - 15.0
  formation:
    shape: column
    spacing: 4.69
  route:
    speed: 2.7
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: 35.27
    waypoints:
    - pos:
      - 26.38
      - 18.66
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -10.44
      - 17.04
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 22.79
      - 14.05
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
    warning_radius: 2.814
    min_separation: 3.5
    max_speed_xy: 8.0
  takeoff_altitude: 15.0
  end_action: hold
  duration: 63.3
  seed: 952561244
