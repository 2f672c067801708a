# Virtual guidance route, scenario 3 (virtual-guidance-route.txt, "Collision Avoidance"):
# an aggressive formation manoeuvre with the 150 m safety distance threshold. Paper: without
# the collision-avoidance module the minimum separation is ~110 m (threshold violated); with
# it the TTCA risk U_ij drives Delta u_psi / Delta u_gamma in the lower-priority UAV and the
# minimum is ~165 m.
#
# Assumptions where the paper is silent (docs/guidance/vgr.md):
# - The manoeuvre is not described; ours is a cross-over: four UAVs in a 300 m line-abreast
#   at 170 m/s (vehicle 1 leads), and at t = 20 s wingmen 2 (300 m right) and 4 (600 m
#   right) swap sides of each other, 4 also dropping 400 m back, so their paths cross.
# - Same point-mass fixed-wing limits as vgr_line_abreast.yaml. Health is 1 for all; at the
#   conflict's onset 2 and 4 fly straight and level at 170 m/s, so their fuzzy values tie and
#   the hierarchy (mission priority) decides: vehicle 4 avoids, and the law holds that
#   decision until the conflict is over (docs/guidance/vgr.md, "latched").
name: vgr_collision
description: >
  VGR scenario 3: two wingmen of a 300 m line-abreast swap slots at 170 m/s; their paths
  cross. Safety distance threshold 150 m.
vehicles:
  - {id: 1, role: leader, airframe: fixed_wing, priority: 4, start: [0.0, 0.0, 3000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 2, airframe: fixed_wing, priority: 3, start: [0.0, 300.0, 3000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 3, airframe: fixed_wing, priority: 2, start: [0.0, -300.0, 3000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 4, airframe: fixed_wing, priority: 1, start: [0.0, 600.0, 3000.0],
     start_heading: 0.0, start_speed: 170.0}
formation:
  leader: 1
  shape: line_abreast          # slots 0, +300 (right), -300, +600 m
  spacing: 300.0
  changes:
    - at_time: 20.0            # the aggressive manoeuvre: 2 and 4 swap sides
      offsets:                 # [forward, right, up] m
        2: [0.0, 600.0, 0.0]
        3: [0.0, -300.0, 0.0]
        4: [-400.0, 300.0, 0.0]
route:
  speed: 170.0
  waypoints:
    - {pos: [40000.0, 0.0, 3000.0], acceptance_radius: 150.0}   # straight north
guidance:
  law: vgr
  rate_hz: 20.0
  params:
    leader_speed: 170.0        # the paper's formation speed, m/s (leader flies the route)
    v_min: 120.0               # speed limits the law plans with = dynamics below
    v_max: 250.0
    psi_dot_max_deg: 10.0      # |psi_dot| <= psi_dot_max (the paper's constraint)
    gamma_max_deg: 20.0        # flight-path angle limit
    k_ap: 1.2                  # = dynamics.fixed_wing.k_psi (track rate realised exactly)
    k_gamma_ap: 1.5            # = dynamics.fixed_wing.k_gamma
dynamics:
  fixed_wing:                  # point-mass FixedWingModel with jet-like limits (paper: F-15)
    v_min: 120.0
    v_max: 250.0
    a_min: -8.0
    a_max: 6.0
    psi_dot_max: 0.17453       # 10 deg/s
    gamma_max: 0.34907         # 20 deg
    gamma_dot_max: 0.17453     # 10 deg/s
    tau_v: 1.0
    k_psi: 1.2
    k_gamma: 1.5
safety:
  collision_radius: 20.0       # m: an F-15 spans 13 m
  warning_radius: 150.0        # m: the paper's safety distance threshold
  min_separation: 250.0
  neighbour_timeout: 2.0
takeoff_altitude: 3000.0
end_action: hold
duration: 100.0
reference:
  paper: virtual-guidance-route.txt
  experiment: "Scenario 3: collision avoidance during an aggressive formation manoeuvre"
  claims:
    safety_distance_threshold_m: 150.0
    without_avoidance_min_distance_m: 110.0
    with_avoidance_min_distance_m: 165.0
    threshold_violated_without_avoidance: true
    threshold_violated_with_avoidance: false
