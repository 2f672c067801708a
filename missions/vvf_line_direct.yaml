# Variant of vvf_line.yaml for the reproduction report: the direct V -> line switch.
#
# The paper gives no command time for its line formation manoeuvre (case 2). vvf_line.yaml
# commands it in two steps (a column first) so that follower 2 must pass through the leader;
# this file commands the line in ONE step, as the paper's text reads, so the report can show
# what the direct switch gives. Everything else is vvf_line.yaml's (see its header).
name: vvf_line_direct
description: >
  VVF case 2 variant: V -> line in one step (follower 2 to the front).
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
    - at_time: 60.0            # the line directly: follower 2 (id 3) to the front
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
