# Improved APF + consistency control (improved-apf-consistency.txt), the paper's experiment.
#
# "We set n = 5 drones, with index 0 as the virtual leader and indices 1-4 as followers ...
# each follower communicates with the virtual leader and its immediate neighbors. ... The
# virtual leader starts at (0, 0, 0) with a target at (19, 19, 19), while followers have
# offsets to form a geometric pattern. Obstacles are placed at various locations."
#
# The virtual leader (index 0) is flown by the law itself (leader_mode: apf): F_t toward the
# route's waypoint, F_o, damping and the loop force. The four followers are the vehicles.
# Not given by the paper, chosen here: the follower offsets (a 2 m square "star" around the
# leader), the obstacles (one sphere right on the leader's straight path, which makes the
# local minimum the loop force exists for, and one beside the path that the followers meet),
# the loop-force threshold eta, and the duration.
# Table 2's gains are stiff: the law sub-steps its own integration to <= 0.01 s, and the
# control rate is 200 Hz (dt = 0.005 s, the errata's advisable step).
# Positions are [north, east, up] m; offsets [forward, right, up] m about the leader's
# heading (the runtime turns the pattern toward the waypoint: 45 degrees here).
name: iapf_target
description: >-
  Virtual leader + 4 followers from (0,0,0) to (19,19,19) through obstacles with the improved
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
  - {type: sphere, center: [7.0, 7.0, 7.0], radius: 1.0}      # on the leader's path
  - {type: sphere, center: [12.0, 14.5, 12.5], radius: 0.8}   # beside it, in a follower's way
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
