scenario: 227
seed: 4989596303751438947
engine: agent
faults:
  wind:
    speed: 2.55
    gust: 1.333
    gust_period_s: 12.068
    direction_deg: 192.9
  packet_loss:
    loss: 0.194
  latency:
    latency_ms: 235.19
    jitter_ms: 35.921
  agent_killed:
    at_s: 15.042
    vehicle: 3
outcome: incomplete
min_separation_m: 4.179618940630124
drawn:
  id: 227
  seed: 4989596303751438947
  campaign: agent
  engine: agent
  law: iapf
  shape: circle
  template: crossing
  vehicles: 4
  spacing_m: 5.96
  speed: 2.47
  duration_s: 68.0
  fence_radius_m: 120.0
  filter: true
  waypoints:
  - - 44.36
    - 23.9
  - - -44.36
    - -23.9
  faults:
    wind:
      speed: 2.55
      gust: 1.333
      gust_period_s: 12.068
      direction_deg: 192.9
    packet_loss:
      loss: 0.194
    latency:
      latency_ms: 235.19
      jitter_ms: 35.921
    agent_killed:
      at_s: 15.042
      vehicle: 3
  formulation: cbf
  changes: []
  swap_at_s: null
mission:
  name: agent_00227
  description: 'campaign ''agent'' scenario 227: iapf, circle, crossing, faults [''agent_killed'',
    ''latency'', ''packet_loss'', ''wind'']'
  vehicles:
  - id: 1
    priority: 4.0
    start:
    - 40.541
    - 21.842
    - 0.0
    start_heading: -151.69
    goal:
    - -48.179
    - -25.958
    - 15.0
  - id: 2
    priority: 3.0
    start:
    - 46.25
    - 20.131
    - 0.0
    start_heading: -151.69
    goal:
    - -42.47
    - -27.669
    - 15.0
  - id: 3
    priority: 2.0
    start:
    - 47.961
    - 25.84
    - 0.0
    start_heading: -151.69
    goal:
    - -40.759
    - -21.96
    - 15.0
  - id: 4
    start:
    - 42.252
    - 27.552
    - 0.0
    start_heading: -151.69
    goal:
    - -46.468
    - -20.248
    - 15.0
  formation:
    shape: circle
    spacing: 5.96
  route:
    speed: 2.47
    start:
    - 44.36
    - 23.9
    - 15.0
    start_heading: -151.69
    waypoints:
    - pos:
      - -44.36
      - -23.9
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
  duration: 68.0
  seed: 2041897571
