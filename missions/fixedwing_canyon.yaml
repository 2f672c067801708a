# yaml-language-server: $schema=schema.json
#
# A fixed-wing canyon run with the virtual-guidance-route law (virtual-guidance-route.txt):
# three fast jets in a 300 m line abreast fly north up a canyon whose walls close in from
# 4 km apart to 700 m for 8 km. The line abreast (600 m wide) no longer fits with the law's
# clearance, so the formation morphs (wingmen drop back into a column) through the narrows
# and re-forms once past. Jet-scale numbers as in the paper: 170 m/s, 1000 m up, ~3.5 min.
#
# Conventions: positions [north, east, up] m about origin; offsets [forward, right, up] m;
# speeds m/s; times s. Fields: missions/README.md.
name: fixedwing_canyon
description: Three fixed-wing jets in line abreast morph through a narrowing canyon.

origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

vehicles:                      # already flying at 170 m/s, north, in their slots
  - {id: 1, role: leader, airframe: fixed_wing, priority: 3, start: [0.0, 0.0, 1000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 2, airframe: fixed_wing, priority: 2, start: [0.0, 300.0, 1000.0],
     start_heading: 0.0, start_speed: 170.0}
  - {id: 3, airframe: fixed_wing, priority: 1, start: [0.0, -300.0, 1000.0],
     start_heading: 0.0, start_speed: 170.0}

formation:
  leader: 1
  shape: line_abreast          # leader, 300 m right, 300 m left
  spacing: 300.0
  topology: leader_follower

route:
  speed: 170.0
  waypoints:                   # only in the wide parts: the narrows are between 0 and 1
    - {pos: [8000.0, 0.0, 1000.0], acceptance_radius: 150.0}
    - {pos: [26000.0, 0.0, 1000.0], acceptance_radius: 150.0}
    - {pos: [33000.0, 0.0, 1000.0], acceptance_radius: 150.0}

obstacles:                     # the canyon walls, 1500 m high (above the flight level)
  - type: polygon              # west wall
    vertices: [[-2000.0, -6000.0], [-2000.0, -2000.0], [10000.0, -2000.0], [12000.0, -350.0],
               [20000.0, -350.0], [22000.0, -2000.0], [36000.0, -2000.0], [36000.0, -6000.0]]
    top: 1500.0
  - type: polygon              # east wall
    vertices: [[-2000.0, 6000.0], [-2000.0, 2000.0], [10000.0, 2000.0], [12000.0, 350.0],
               [20000.0, 350.0], [22000.0, 2000.0], [36000.0, 2000.0], [36000.0, 6000.0]]
    top: 1500.0

geofence:
  inclusion:
    - polygon: [[-5000.0, -8000.0], [45000.0, -8000.0], [45000.0, 8000.0], [-5000.0, 8000.0]]
  min_alt: 300.0
  max_alt: 3000.0
  action: rtl

guidance:
  law: vgr
  rate_hz: 20.0
  params:                      # as the paper's scenario (docs/guidance/vgr.md)
    leader_speed: 170.0
    v_min: 120.0               # = dynamics.fixed_wing.v_min
    v_max: 250.0
    psi_dot_max_deg: 10.0
    gamma_max_deg: 20.0
    k_ap: 1.2                  # = dynamics.fixed_wing.k_psi
    k_gamma_ap: 1.5            # = dynamics.fixed_wing.k_gamma
    morph: true                # reshape the formation for the narrows

dynamics:
  fixed_wing:                  # jet-like limits (the default model is a small UAV)
    v_min: 120.0
    v_max: 250.0
    a_min: -8.0
    a_max: 6.0
    psi_dot_max: 0.17453       # rad/s = 10 deg/s
    gamma_max: 0.34907         # rad = 20 deg
    gamma_dot_max: 0.17453
    k_psi: 1.2
    k_gamma: 1.5

safety:
  collision_radius: 50.0
  warning_radius: 150.0
  min_separation: 250.0

takeoff_altitude: 1000.0       # for the uploaded items: a takeoff to the flight level
end_action: hold               # loiter at the canyon exit
duration: 215.0
