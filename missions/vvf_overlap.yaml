# Velocity vector field, case 1 (velocity-vector-field-anti-collision.txt, "Formation
# Transformation to Overlapping Targets"): one leader and two followers fly a triangle; at
# t = 113 s both followers are commanded to the SAME slot, 100 m directly behind the leader.
# Without avoidance they collide; with it the paper reports a minimum distance of 61 m.
#
# Assumptions where the paper is silent or inconsistent (docs/guidance/vvf.md):
# - Start: the printed start (leader (0,0), followers (-100,0) and (100,0)) is collinear although
#   the text calls it an isosceles triangle with followers 140 m apart; we use the right-angled V
#   that fits those distances: each follower 100 m from the leader, 45 deg behind, 141 m apart.
# - The common slot is 100 m behind the leader, outside the leader's 80 m threat radius, so the
#   leader-avoidance field does not fight the traction at the target itself.
# - Multicopter-like vehicles at 20 m altitude, leader cruise k1 = 4 m/s toward a far waypoint.
name: vvf_overlap
description: >
  VVF case 1: both followers commanded to the same slot behind the leader at t = 113 s.
vehicles:
  - {id: 1, role: leader, priority: 3, start: [0.0, 0.0, 20.0]}
  - {id: 2, role: follower, priority: 2, start: [-70.71, -70.71, 20.0]}
  - {id: 3, role: follower, priority: 1, start: [-70.71, 70.71, 20.0]}
formation:
  leader: 1
  shape: custom
  # [forward, right, up] in the leader's body frame: the right-angled V of the start.
  offsets:
    2: [-70.71, -70.71, 0.0]
    3: [-70.71, 70.71, 0.0]
  topology: bidirectional_leader_follower
  changes:
    - at_time: 113.0          # the paper's command time
      offsets:
        2: [-100.0, 0.0, 0.0]  # both followers: the same point behind the leader
        3: [-100.0, 0.0, 0.0]
route:
  speed: 4.0                   # leader cruise (k1 = 4 m/s far from the waypoint)
  waypoints:
    - {pos: [5000.0, 0.0, 20.0], acceptance_radius: 5.0}   # far ahead: a straight leg
guidance:
  law: vvf
  rate_hz: 10.0                # the paper's 10 Hz communication rate (dt = 0.1 s)
  params:
    k1: 4.0       # leader traction gain, m/s
    s1: 100.0     # S1, m
    sm: 300.0     # S_m, m
    k2: 4.0       # follower traction gain, m/s
    d_tmax: 50.0  # d_Tmax, m
    r_max: 80.0   # threat radius R_max, m
    b1: 20.0      # warning radius b1, m
    b2: 20.0      # leader's warning radius b2, m
    k3: 2.0       # threat-avoidance gain (paper's sensitivity section)
    k4: 3.0       # leader-avoidance gain
safety:
  collision_radius: 5.0        # m: point-mass vehicles; the paper's "collision" is distance 0
  warning_radius: 20.0         # m: the paper's warning radius b
  min_separation: 20.0
takeoff_altitude: 20.0
end_action: hold
duration: 300.0
reference:
  paper: velocity-vector-field-anti-collision.txt
  experiment: "Case 1: formation transformation to overlapping targets (Fig. 5, Table 4)"
  claims:
    command_time_s: 113
    without_avoidance_min_distance_m: 0.0
    without_avoidance_collision_time_s: 130
    with_avoidance_min_distance_m: 61.0
    with_avoidance_min_distance_time_s: 138
    with_avoidance_steady_distance_m: 66.0
    collision_with_avoidance: false
