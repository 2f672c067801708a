name: agent
seed: 2026
scenarios: 1000
engine: agent
filter: true
formulation: cbf
laws:
- apf
- hvk
- iapf
- show_apf
- vgr
- vvf
shapes:
- line_abreast
- line_astern
- wedge
- column
- circle
- grid
templates:
- route
- crossing
- head_on
- formation_change
vehicles:
- 3
- 8
duration_s:
- 60.0
- 120.0
spacing_m:
- 4.0
- 8.0
speed:
- 2.0
- 5.0
fence_radius_m: 120.0
step_s: 0.05
faults:
  gps_noise:
    probability: 0.3
    std_m:
    - 0.1
    - 0.5
  wind:
    probability: 0.3
    speed:
    - 0.5
    - 4.0
    gust:
    - 0.0
    - 2.0
    gust_period_s:
    - 4.0
    - 15.0
  dead_neighbour:
    probability: 0.15
    at_s:
    - 20.0
    - 60.0
  packet_loss:
    probability: 0.4
    loss:
    - 0.0
    - 0.3
  latency:
    probability: 0.4
    latency_ms:
    - 0.0
    - 300.0
    jitter_ms:
    - 0.0
    - 100.0
  duplicates:
    probability: 0.2
    rate:
    - 0.0
    - 0.1
  telemetry_freeze:
    probability: 0.15
    at_s:
    - 10.0
    - 40.0
    for_s:
    - 1.0
    - 5.0
  agent_killed:
    probability: 0.1
    at_s:
    - 10.0
    - 40.0
