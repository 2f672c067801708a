# Variant of iapf_target.yaml for the reproduction report: without the trap.
#
# iapf_target.yaml puts one sphere right on the virtual leader's straight path (the local
# minimum the loop force exists for: a traditional APF stops in front of it) and one beside
# the path. This file keeps only the second one, so the "30 % lower error" comparison can be
# reported with and without the trap. Everything else is iapf_target.yaml's (see its header).
name: iapf_target_no_trap
description: >-
  Virtual leader + 4 followers from (0,0,0) to (19,19,19) past one obstacle (no trap) with the improved
  APF and consistency control (Table 2 parameters); compare with law 'apf' (traditional APF).
duration: 240.0
seed: 0
guidance:
  law: iapf
  rate_hz: 200.0
  params:                 # Table 2
    alpha: 10.0           # consistency gain
    gamma: 3.0            # velocity gain
    a: 0.1                # variable-gain coefficients a, b
    b: 0.01
    alpha1: 1.0           # target attraction
    alpha2: 1.0           # balance point attraction
    alpha3: 10.0          # anti-collision
    alpha4: 400.0         # obstacle repulsion
    alpha5: 50.0          # damping
    alpha6: 1.0           # loop force
    k1: 500.0             # force weights k1..k4
    k2: 10.0
    k3: 100.0
    k4: 1.0
    d_tmin: 10.0          # distance thresholds, m
    d_bmin: 0.005
    d_safe: 0.05
    d_o: 2.0
    eta: 0.5              # not in the paper
    leader_mode: apf
route:
  start: [0.0, 0.0, 0.0]  # the virtual leader's start
  speed: 0.5              # only the runtime's reference; the law flies its own leader
  waypoints:
    - pos: [19.0, 19.0, 19.0]
      acceptance_radius: 0.5
formation:
  leader: virtual
  shape: custom
  topology: ring          # followers 1-2-3-4-1, each also hearing the leader
  offsets:
    1: [2.0, 0.0, 0.0]
    2: [0.0, 2.0, 0.0]
    3: [-2.0, 0.0, 0.0]
    4: [0.0, -2.0, 0.0]
vehicles:
  - {id: 1, start: [1.414, 1.414, 0.0]}
  - {id: 2, start: [-1.414, 1.414, 0.0]}
  - {id: 3, start: [-1.414, -1.414, 0.0]}
  - {id: 4, start: [1.414, -1.414, 0.0]}
obstacles:
  - {type: sphere, center: [12.0, 14.5, 12.5], radius: 0.8}   # beside the leader's path, in a follower's way
safety:
  collision_radius: 0.3
  warning_radius: 1.0
  min_separation: 1.0
reference:
  paper: improved-apf-consistency.txt
  experiment: >-
    5 agents (virtual leader + 4 followers) from (0,0,0) to (19,19,19) with Table 2's
    parameters and obstacles on the way; compared with a traditional potential field.
  claims:
    avg_position_error_reduction_vs_traditional_apf: 0.30   # "approximately 30%"
    recovery_time_ratio_vs_traditional_apf: 0.5              # "cut by half"
    reaches_target: true
    collisions: 0
