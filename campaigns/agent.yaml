# The fault campaign on the real agent stack (fly_lockstep: agents, swarm bus, failsafes, mock
# vehicles, faulty links): every template and every fault kind of the issue. Costlier per
# scenario than the sim engine (docs/campaign.md has measured figures). Fault times are on
# the lockstep clock (power-on = 0; the formation is up at about 13 s without faults).
name: agent
seed: 2026
scenarios: 1000
engine: agent
filter: true
laws: [apf, hvk, iapf, show_apf, vgr, vvf]
shapes: [line_abreast, line_astern, wedge, column, circle, grid]
templates: [route, crossing, head_on, formation_change]
vehicles: [3, 8]
duration_s: [60.0, 120.0]
spacing_m: [4.0, 8.0]
speed: [2.0, 5.0]
fence_radius_m: 120.0
# the mock vehicles step at 20 Hz, once per agent tick (the agents fly at 20 Hz): 2.5 times
# fewer mock steps than the engine's 50 Hz default, for a coarser wait on each message hop
# (docs/campaign.md, "The lockstep step" and "Step check")
step_s: 0.05
faults:
  gps_noise: {probability: 0.3, std_m: [0.1, 0.5]}
  wind: {probability: 0.3, speed: [0.5, 4.0], gust: [0.0, 2.0], gust_period_s: [4.0, 15.0]}
  dead_neighbour: {probability: 0.15, at_s: [20.0, 60.0]}   # stalls mid-air: hovers, deaf
  packet_loss: {probability: 0.4, loss: [0.0, 0.3]}
  latency: {probability: 0.4, latency_ms: [0.0, 300.0], jitter_ms: [0.0, 100.0]}
  duplicates: {probability: 0.2, rate: [0.0, 0.1]}
  telemetry_freeze: {probability: 0.15, at_s: [10.0, 40.0], for_s: [1.0, 5.0]}
  agent_killed: {probability: 0.1, at_s: [10.0, 40.0]}
