# Virtual guidance route, scenario 2 (virtual-guidance-route.txt, "Obstacle Avoidance"): a
# narrow canyon. Paper: the formation morphs from line-abreast to line-astern to traverse the
# canyon in sequence, then reliably re-forms the original shape.
#
# Assumptions where the paper is silent (docs/guidance/vgr.md):
# - The canyon: two walls (unbounded-height polygons) 5 km long, 400 m apart, centred on the
#   leader's straight route north. With the law's 120 m wall clearance only a 160 m lane is
#   clear, narrower than the 250 m needed between two slots: the conflict check must stack
#   the wingmen one behind the other (line-astern, 300 m steps).
# - The formation starts already joined (line-abreast 300 m, vehicle 1 leading, 170 m/s) so
#   the run is about the canyon: the walls enter the 6 km look-ahead at ~53 s, the canyon
#   spans north 15-20 km (leader inside at ~88-118 s), and the slots revert once the whole
#   formation plus 600 m is clear.
# - Same point-mass fixed-wing limits as vgr_line_abreast.yaml.
name: vgr_canyon
description: >
  VGR scenario 2: a 300 m line-abreast of four fixed-wing UAVs morphs to line-astern to pass a
  400 m wide, 5 km long canyon at 170 m/s and re-forms after it.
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
route:
  speed: 170.0
  waypoints:
    - {pos: [60000.0, 0.0, 3000.0], acceptance_radius: 150.0}   # straight north through the canyon
obstacles:                     # [north, east] m; unbounded height
  - type: polygon              # west wall
    vertices: [[15000.0, -200.0], [20000.0, -200.0], [20000.0, -5000.0], [15000.0, -5000.0]]
  - type: polygon              # east wall
    vertices: [[15000.0, 200.0], [15000.0, 5000.0], [20000.0, 5000.0], [20000.0, 200.0]]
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
    morph_clearance: 120.0     # m from a wall to a slot's lane
    morph_min_separation: 250.0  # m between two morphed slots
    morph_lookahead: 6000.0    # m checked ahead (35 s at 170 m/s)
    morph_long_step: 300.0     # m per longitudinal step: line-astern spacing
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
duration: 200.0
reference:
  paper: virtual-guidance-route.txt
  experiment: "Scenario 2: constrained canyon, line-abreast -> line-astern -> re-form"
  claims:
    obstacle_type: constrained canyon
    adapted_formation_shape: line_astern
    reformation_success: true
