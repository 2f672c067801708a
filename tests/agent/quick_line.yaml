# A short velocity-vector-field line-formation mission for the agent's end-to-end tests:
# three multicopters take off to 4 m, fly north in a line abreast, switch to a line astern
# (a formation change the followers must sort out), and land. About 15 s of formation flight.
name: quick_line
origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}
vehicles:
  - {id: 1, role: leader, priority: 3.0, start: [0.0, 0.0, 0.0]}
  - {id: 2, priority: 2.0, start: [0.0, 6.0, 0.0]}
  - {id: 3, priority: 1.0, start: [0.0, -6.0, 0.0]}
formation:
  leader: 1
  shape: custom
  offsets:
    2: [0.0, 6.0, 0.0]
    3: [0.0, -6.0, 0.0]
  topology: bidirectional_leader_follower
  changes:
    - at_waypoint: 0
      offsets:
        2: [-6.0, 0.0, 0.0]
        3: [-12.0, 0.0, 0.0]
route:
  speed: 3.0
  waypoints:
    - {pos: [12.0, 0.0, 4.0], acceptance_radius: 2.0}
    - {pos: [28.0, 0.0, 4.0], acceptance_radius: 2.0}
geofence:
  inclusion:
    - polygon: [[-30.0, -30.0], [70.0, -30.0], [70.0, 30.0], [-30.0, 30.0]]
  max_alt: 20.0
  action: hold
guidance:
  law: vvf
  rate_hz: 20.0
  params: {k1: 3.0, s1: 10.0, sm: 30.0, k2: 3.0, d_tmax: 8.0, r_max: 5.0, b1: 2.0, b2: 2.0, k3: 2.0, k4: 2.0}
safety:
  collision_radius: 1.0
  warning_radius: 2.0
  min_separation: 4.0
takeoff_altitude: 4.0
end_action: land
duration: 60.0
