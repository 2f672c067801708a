# yaml-language-server: $schema=schema.json
#
# The smallest useful formation flight, for quick checks and CI: a leader and one follower
# in column, a 25 m leg north and a 10 m step east, then land. About 15 s in the air.
# Positions [north, east, up] m about origin; offsets [forward, right, up] m (missions/README.md).
name: demo_small
description: Two multicopters in column, one short leg, land.

origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

vehicles:
  - {id: 1, role: leader, priority: 2.0, start: [0.0, 0.0, 0.0]}
  - {id: 2, priority: 1.0, start: [-6.0, 0.0, 0.0]}   # its column slot, 6 m behind

formation:
  leader: 1
  shape: column
  spacing: 6.0
  topology: bidirectional_leader_follower

route:
  speed: 3.0
  waypoints:
    - pos: [25.0, 0.0, 8.0]
    - pos: [25.0, 10.0, 8.0]

geofence:
  inclusion:
    - circle: {center: [10.0, 5.0], radius: 40.0}
  max_alt: 20.0

guidance:
  law: vvf
  params: {s1: 10.0, sm: 30.0, d_tmax: 5.0, r_max: 5.0, b1: 2.0, b2: 2.0}   # drone scale, see demo.yaml

safety:
  collision_radius: 1.0
  warning_radius: 2.5
  min_separation: 4.0

takeoff_altitude: 8.0
end_action: land
duration: 45.0
