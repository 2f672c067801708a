# Virtual guidance route, scenario 1 (virtual-guidance-route.txt, "Formation Keeping"):
# four fixed-wing UAVs start dispersed, join a line-abreast formation with 300 m spacing and
# hold it through a coordinated turn at 170 m/s. Paper: steady-state tracking error < 5 m.
#
# Assumptions where the paper is silent (docs/guidance/vgr.md):
# - The paper flies a nonlinear F-15 model; we fly the point-mass FixedWingModel of
#   companion/core/dynamics.py with jet-like limits (below), at 3000 m, no wind.
# - Leader-follower: vehicle 1 leads and flies the route itself at 170 m/s; wingmen 2, 3, 4
#   take the line-abreast slots 300 m right, 300 m left and 600 m right of it.
# - Dispersed starts: 1.8-3.5 km behind and up to 1.5 km to the side, +-100 m in altitude,
#   all at 170 m/s on headings within 20 deg of north.
# - Coordinated turn: after a 20 km straight leg the route follows a 90 deg right arc of
#   5 km radius (waypoints every 2.5 deg): about 1.95 deg/s, 0.6 g of turn acceleration.
#   The outer wingman (600 m out) needs ~190 m/s, the inner one ~160 m/s.
name: vgr_line_abreast
description: >
  VGR scenario 1: 4 fixed-wing UAVs join a 300 m line-abreast from dispersed starts and hold
  it through a coordinated 90 deg turn at 170 m/s.
vehicles:
  - {id: 1, role: leader, airframe: fixed_wing, priority: 4, start: [0.0, 0.0, 3000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 2, airframe: fixed_wing, priority: 3, start: [-2500.0, 1200.0, 2900.0],
     start_heading: 15.0, start_speed: 170.0}
  - {id: 3, airframe: fixed_wing, priority: 2, start: [-1800.0, -1500.0, 3100.0],
     start_heading: -20.0, start_speed: 170.0}
  - {id: 4, airframe: fixed_wing, priority: 1, start: [-3500.0, 300.0, 3000.0],
     start_heading: 5.0, start_speed: 170.0}
formation:
  leader: 1
  shape: line_abreast          # slots 0, +300 (right), -300, +600 m
  spacing: 300.0               # the paper's inter-vehicle spacing
route:
  speed: 170.0
  waypoints:
    - {pos: [20000.0, 0.0, 3000.0], acceptance_radius: 150.0}   # 20 km straight leg north
    - {pos: [20218.1, 4.8, 3000.0], acceptance_radius: 100.0}
    - {pos: [20435.8, 19.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [20652.6, 42.8, 3000.0], acceptance_radius: 100.0}
    - {pos: [20868.2, 76.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [21082.2, 118.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [21294.1, 170.4, 3000.0], acceptance_radius: 100.0}
    - {pos: [21503.5, 231.4, 3000.0], acceptance_radius: 100.0}
    - {pos: [21710.1, 301.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [21913.4, 380.6, 3000.0], acceptance_radius: 100.0}
    - {pos: [22113.1, 468.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [22308.7, 564.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [22500.0, 669.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [22686.5, 783.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [22867.9, 904.2, 3000.0], acceptance_radius: 100.0}
    - {pos: [23043.8, 1033.2, 3000.0], acceptance_radius: 100.0}
    - {pos: [23213.9, 1169.8, 3000.0], acceptance_radius: 100.0}
    - {pos: [23378.0, 1313.6, 3000.0], acceptance_radius: 100.0}
    - {pos: [23535.5, 1464.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [23686.4, 1622.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [23830.2, 1786.1, 3000.0], acceptance_radius: 100.0}
    - {pos: [23966.8, 1956.2, 3000.0], acceptance_radius: 100.0}
    - {pos: [24095.8, 2132.1, 3000.0], acceptance_radius: 100.0}
    - {pos: [24217.0, 2313.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [24330.1, 2500.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [24435.1, 2691.3, 3000.0], acceptance_radius: 100.0}
    - {pos: [24531.5, 2886.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [24619.4, 3086.6, 3000.0], acceptance_radius: 100.0}
    - {pos: [24698.5, 3289.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [24768.6, 3496.5, 3000.0], acceptance_radius: 100.0}
    - {pos: [24829.6, 3705.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [24881.5, 3917.8, 3000.0], acceptance_radius: 100.0}
    - {pos: [24924.0, 4131.8, 3000.0], acceptance_radius: 100.0}
    - {pos: [24957.2, 4347.4, 3000.0], acceptance_radius: 100.0}
    - {pos: [24981.0, 4564.2, 3000.0], acceptance_radius: 100.0}
    - {pos: [24995.2, 4781.9, 3000.0], acceptance_radius: 100.0}
    - {pos: [25000.0, 5000.0, 3000.0], acceptance_radius: 100.0}
    - {pos: [25000.0, 25000.0, 3000.0], acceptance_radius: 150.0}   # then straight east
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
duration: 240.0
reference:
  paper: virtual-guidance-route.txt
  experiment: "Scenario 1: line-abreast formation keeping through a coordinated turn"
  claims:
    formation_shape: line_abreast
    spacing_m: 300.0
    speed_m_s: 170.0
    vehicles: 4
    steady_state_error_max_m: 5.0
