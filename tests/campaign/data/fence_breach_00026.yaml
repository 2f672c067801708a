# campaigns/default.yaml scenario 26, exported before the wind fix (docs/campaign.md)
scenario: 26
seed: 4358408267261260074
engine: sim
faults:
  gps_noise:
    std_m: 0.565
  wind:
    speed: 2.449
    gust: 0.989
    gust_period_s: 13.828
    direction_deg: 15.5
outcome: fence_breach
min_separation_m: 3.464697526510921
drawn:
  id: 26
  seed: 4358408267261260074
  campaign: default
  engine: sim
  law: hvk
  shape: wedge
  template: route
  vehicles: 4
  spacing_m: 5.03
  speed: 3.91
  duration_s: 116.2
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 47.86
    - -20.96
  - - -21.0
    - -44.27
  - - 52.88
    - 4.38
  - - 12.66
    - -37.99
  faults:
    gps_noise:
      std_m: 0.565
    wind:
      speed: 2.449
      gust: 0.989
      gust_period_s: 13.828
      direction_deg: 15.5
mission:
  name: default_00026
  description: 'campaign ''default'' scenario 26: hvk, wedge, route, faults [''gps_noise'',
    ''wind'']'
  vehicles:
  - id: 1
    priority: 4.0
    start:
    - 4.787
    - -2.096
    - 15.0
    start_heading: -23.65
    goal:
    - 17.447
    - -40.086
    - 15.0
  - id: 2
    priority: 3.0
    start:
    - 2.197
    - 4.529
    - 15.0
    start_heading: -23.65
    goal:
    - 14.857
    - -33.461
    - 15.0
  - id: 3
    priority: 2.0
    start:
    - -1.839
    - -4.686
    - 15.0
    start_heading: -23.65
    goal:
    - 10.821
    - -42.676
    - 15.0
  - id: 4
    start:
    - -0.393
    - 11.154
    - 15.0
    start_heading: -23.65
    goal:
    - 12.267
    - -26.836
    - 15.0
  formation:
    spacing: 5.03
  route:
    speed: 3.91
    start:
    - 0.0
    - 0.0
    - 15.0
    start_heading: -23.65
    waypoints:
    - pos:
      - 47.86
      - -20.96
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - -21.0
      - -44.27
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 52.88
      - 4.38
      - 15.0
      acceptance_radius: 3.0
    - pos:
      - 12.66
      - -37.99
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
  duration: 116.2
  seed: 742109482
