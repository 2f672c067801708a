# Hierarchical Voronoi + K-shortest cooperative planner (hierarchical-voronoi-kshortest.txt),
# simulation case "same start point": two fixed-wing drones, speeds 160-220 m/s, K = 3, circular threats,
# synchronised arrival at the target area, paths smoothed with arcs of R >= R_min.
# Case 1: both drones start from the same point (37) toward the same target (38).
#
# Assumptions (docs/guidance/hvk.md):
# - The paper gives no threat map. This is our own: 20 threat circles (radius 43-66 km) on a
#   staggered 5 x 4 grid between 140 and 890 km north, start near the origin, target area
#   1130 km north, so the corridor paths are ~1300 km long as in the paper.
# - "Start point 37 / target 38" are single points in the paper; two aircraft cannot share one,
#   so each has its own start and goal 4 km apart (the same Voronoi entry and exit vertices).
# - arrival_time: the printed cooperative cost lambda*W + (1-lambda)*T only grows with T, so by
#   itself it picks the EARLIEST common time in S (about 1.6 h here, near V_max). The paper's
#   T_a = 2 h (its speeds are exactly L / 7200 s) must have been imposed; we impose it too.
#   Remove it to let the planner choose T_a.
# - Flight altitude 8 km (H0, not given). guidance.rate_hz is 1 Hz: a 2 h flight is 7200 ticks
#   (144k at 20 Hz); at ~180 m/s a tick moves 180 m, small against the >= 1.2 km arcs and the
#   100 km corridor legs, and per-tick path following is O(1) (a window search).
name: hvk_same_start
description: >
  HVK planner, same start point: two fixed-wing drones synchronise their arrival after a threat field.
vehicles:
  - {id: 1, role: leader, priority: 2, airframe: fixed_wing, start: [0.0, -2000.0, 8000.0],
     start_heading: 0.0, start_speed: 180.0, goal: [1130000.0, -2000.0, 8000.0]}
  - {id: 2, role: follower, priority: 1, airframe: fixed_wing, start: [0.0, 2000.0, 8000.0],
     start_heading: 0.0, start_speed: 180.0, goal: [1130000.0, 2000.0, 8000.0]}
formation:
  leader: 1
  shape: line_abreast
  spacing: 4000.0
obstacles:                     # threat circles: [north, east] m, radius m, threat weight
  - {type: cylinder, center: [153000, -284000], radius: 64000, threat: 1.0}
  - {type: cylinder, center: [141000, -83000], radius: 62000, threat: 1.0}
  - {type: cylinder, center: [148000, 59000], radius: 48000, threat: 1.0}
  - {type: cylinder, center: [181000, 274000], radius: 45000, threat: 1.0}
  - {type: cylinder, center: [340000, -188000], radius: 53000, threat: 1.0}
  - {type: cylinder, center: [354000, 13000], radius: 60000, threat: 1.0}
  - {type: cylinder, center: [337000, 138000], radius: 50000, threat: 1.0}
  - {type: cylinder, center: [346000, 367000], radius: 63000, threat: 1.0}
  - {type: cylinder, center: [507000, -240000], radius: 54000, threat: 1.0}
  - {type: cylinder, center: [534000, -117000], radius: 43000, threat: 1.0}
  - {type: cylinder, center: [499000, 117000], radius: 60000, threat: 1.0}
  - {type: cylinder, center: [544000, 280000], radius: 52000, threat: 1.0}
  - {type: cylinder, center: [696000, -193000], radius: 66000, threat: 1.0}
  - {type: cylinder, center: [691000, 7000], radius: 58000, threat: 1.0}
  - {type: cylinder, center: [718000, 160000], radius: 61000, threat: 1.0}
  - {type: cylinder, center: [684000, 342000], radius: 46000, threat: 1.0}
  - {type: cylinder, center: [842000, -302000], radius: 61000, threat: 1.0}
  - {type: cylinder, center: [867000, -62000], radius: 65000, threat: 1.0}
  - {type: cylinder, center: [862000, 123000], radius: 58000, threat: 1.0}
  - {type: cylinder, center: [889000, 264000], radius: 46000, threat: 1.0}
guidance:
  law: hvk
  rate_hz: 1.0
  params:
    k_paths: 3                 # K candidate paths per drone (paper)
    v_min: 160.0               # m/s (paper)
    v_max: 220.0               # m/s (paper)
    lam: 0.5                   # lambda of the cooperative function (paper's example)
    k: 0.5                     # edge weight length/threat (not given in the paper)
    n_max: 3.0                 # max normal load factor, g (paper: 2-3 g) -> R_min = 922 m
    arrival_time: 7200.0       # T_a = 2 h, imposed (see above)
    min_separation: 1000.0     # m between the planned timed trajectories
    conflict_radius: 1000.0    # m: traffic rules act closer than this
dynamics:
  fixed_wing:
    v_min: 160.0
    v_max: 220.0
    a_min: -5.0
    a_max: 5.0
    psi_dot_max: 0.1734        # rad/s = g*sqrt(n_max^2-1)/V_min (3 g at 160 m/s)
    gamma_max: 0.35
    gamma_dot_max: 0.1
    ground_down: 0.0
safety:
  collision_radius: 50.0       # m: jet-sized aircraft
  warning_radius: 1000.0       # m
  min_separation: 1000.0
  max_speed_xy: 220.0
takeoff_altitude: 8000.0
end_action: hold
duration: 7500.0
reference:
  paper: hierarchical-voronoi-kshortest.txt
  experiment: "Simulation, same start point"
  claims:
    arrival_time_s: 7200
    lead_path_length_km: 1320
    lead_path_rank: 2            # the lead took the second-shortest candidate
    lead_speed_mps: 183.3
    follower_path_length_km: 1300
    follower_path_rank: 1
    follower_speed_mps: 180.5
    turn_radius_m: 500
    collisions: 0
