# Velocity vector field, case 2 (velocity-vector-field-anti-collision.txt, "Line Formation
# Maneuver"): the triangle becomes a line along the track with follower 1 (id 2) behind the
# leader and follower 2 (id 3) in front. The paper: without avoidance follower 2 hits the
# leader (distance 0 at t = 210 s); with avoidance the leader-follower minimum is 43 m (t = 186 s).
#
# Assumptions (docs/guidance/vvf.md):
# - Start: the right-angled V (each follower 100 m from the leader, 45 deg behind), see
#   vvf_overlap.yaml for why the printed start positions cannot be used.
# - The paper gives no command time. A direct V -> line switch moves follower 2 along a straight
#   line in the leader's frame that passes 38 m from the leader, so nobody would collide without
#   avoidance. To make the follower actually pass THROUGH the leader's position (the situation
#   the paper describes), the transition is commanded in two steps: at t = 60 s a column
#   (follower 2 100 m directly behind the leader, follower 1 200 m behind), and at t = 160 s the
#   line (follower 2 100 m in front, follower 1 100 m behind). Follower 2 must overtake the
#   leader along its own track.
name: vvf_line
description: >
  VVF case 2: V -> column -> line with follower 2 overtaking the leader along its track.
vehicles:
  - {id: 1, role: leader, priority: 3, start: [0.0, 0.0, 20.0]}
  - {id: 2, role: follower, priority: 2, start: [-70.71, -70.71, 20.0]}
  - {id: 3, role: follower, priority: 1, start: [-70.71, 70.71, 20.0]}
formation:
  leader: 1
  shape: custom
  offsets:                     # [forward, right, up], leader body frame
    2: [-70.71, -70.71, 0.0]
    3: [-70.71, 70.71, 0.0]
  topology: bidirectional_leader_follower
  changes:
    - at_time: 60.0            # column behind the leader
      offsets:
        2: [-200.0, 0.0, 0.0]
        3: [-100.0, 0.0, 0.0]
    - at_time: 160.0           # the line: follower 2 (id 3) to the front
      offsets:
        2: [-100.0, 0.0, 0.0]
        3: [100.0, 0.0, 0.0]
route:
  speed: 4.0
  waypoints:
    - {pos: [5000.0, 0.0, 20.0], acceptance_radius: 5.0}
guidance:
  law: vvf
  rate_hz: 10.0
  params:
    k1: 4.0
    s1: 100.0
    sm: 300.0
    k2: 4.0
    d_tmax: 50.0
    r_max: 80.0
    b1: 20.0
    b2: 20.0
    k3: 2.0
    k4: 3.0
safety:
  collision_radius: 5.0
  warning_radius: 20.0
  min_separation: 20.0
takeoff_altitude: 20.0
end_action: hold
duration: 300.0
reference:
  paper: velocity-vector-field-anti-collision.txt
  experiment: "Case 2: line formation manoeuvre (Table 4)"
  claims:
    without_avoidance_min_distance_m: 0.0
    without_avoidance_collision_time_s: 210
    with_avoidance_min_distance_m: 43.0
    with_avoidance_min_distance_time_s: 186
    collision_with_avoidance: false
