# yaml-language-server: $schema=schema.json
#
# A drone-show-style transition with the consensus-aware APF (drone-show-consensus-apf.txt):
# twelve small show drones hold a 3 x 4 grid 15 m up, expand into a ring, then fold into a line.
# Each change moves every drone at once along crossing paths, so the law's inter-drone
# repulsion (d_min .. d_max) is what keeps them apart, and the fence's walls push back at the
# edge of the show area. About 40 s.
#
# Conventions: positions [north, east, up] m about origin; offsets [forward, right, up] m in
# the (virtual) leader's frame; speeds m/s; times s. Fields: missions/README.md.
name: show_transition
description: Twelve show drones, grid -> ring -> line, about a fixed virtual leader 15 m up.

origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

vehicles:            # parked on the ground under their grid slots, 2.5 m apart
  - {id: 1, start: [2.5, -3.75, 0.0]}
  - {id: 2, start: [2.5, -1.25, 0.0]}
  - {id: 3, start: [2.5, 1.25, 0.0]}
  - {id: 4, start: [2.5, 3.75, 0.0]}
  - {id: 5, start: [0.0, -3.75, 0.0]}
  - {id: 6, start: [0.0, -1.25, 0.0]}
  - {id: 7, start: [0.0, 1.25, 0.0]}
  - {id: 8, start: [0.0, 3.75, 0.0]}
  - {id: 9, start: [-2.5, -3.75, 0.0]}
  - {id: 10, start: [-2.5, -1.25, 0.0]}
  - {id: 11, start: [-2.5, 1.25, 0.0]}
  - {id: 12, start: [-2.5, 3.75, 0.0]}

formation:
  leader: virtual    # no drone leads: the formation is placed about route.start
  shape: grid        # 3 rows of 4, 2.5 m apart (rows centred on the leader)
  spacing: 2.5
  topology: all_to_all
  changes:
    # As a show designer would, each drone gets the new slot nearest its bearing from the
    # centre, so the paths fan out instead of all crossing the middle (a drone-show planner's
    # job; the law then only has to sort out the near misses).
    - at_time: 12.0
      shape: custom  # ring of radius 6 m, neighbours 3.1 m apart
      offsets:
        1: [4.24, -4.24, 0.0]
        2: [5.80, -1.55, 0.0]
        3: [5.80, 1.55, 0.0]
        4: [4.24, 4.24, 0.0]
        5: [1.55, -5.80, 0.0]
        6: [-1.55, -5.80, 0.0]
        7: [-1.55, 5.80, 0.0]
        8: [1.55, 5.80, 0.0]
        9: [-4.24, -4.24, 0.0]
        10: [-5.80, -1.55, 0.0]
        11: [-5.80, 1.55, 0.0]
        12: [-4.24, 4.24, 0.0]
    - at_time: 26.0
      shape: custom  # one line across, 2 m apart (22 m long), in the ring's east-west order
      offsets:
        1: [0.0, -5.0, 0.0]
        2: [0.0, -1.0, 0.0]
        3: [0.0, 1.0, 0.0]
        4: [0.0, 7.0, 0.0]
        5: [0.0, -9.0, 0.0]
        6: [0.0, -11.0, 0.0]
        7: [0.0, 11.0, 0.0]
        8: [0.0, 9.0, 0.0]
        9: [0.0, -7.0, 0.0]
        10: [0.0, -3.0, 0.0]
        11: [0.0, 3.0, 0.0]
        12: [0.0, 5.0, 0.0]

route:
  start: [0.0, 0.0, 15.0]   # the virtual leader stays here (no waypoints)
  start_heading: 0.0
  waypoints: []

geofence:            # the show area: a 20 m circle, 30 m ceiling
  inclusion:
    - circle: {center: [0.0, 0.0], radius: 20.0}
  max_alt: 30.0
  action: hold

guidance:
  law: show_apf
  rate_hz: 20.0
  params:            # the article's ranges for a dense show (docs/guidance/show_apf.md)
    d_min: 1.0       # m: never closer than this
    d_max: 3.0       # m: neighbours further away do not repel
    nominal_speed: 2.0   # m/s: a gentle show pace

safety:
  collision_radius: 0.5
  warning_radius: 1.0
  min_separation: 1.5    # between any two slots of every formation

takeoff_altitude: 15.0
end_action: land
duration: 40.0
