# yaml-language-server: $schema=schema.json
#
# The default demo (`make demo`): three small multicopters take off to 10 m, fly north in a
# wedge behind the leader, swap the followers' sides on the way (their paths cross behind the
# leader, so the guidance law's collision avoidance has to sort it out), turn east and land.
# About 50 s from takeoff to touchdown at 4 m/s.
#
# Conventions: positions are [north, east, up] metres about `origin`; formation offsets are
# [forward, right, up] metres in the leader's frame; speeds m/s, times s, angles degrees.
# Check it with `companion validate missions/demo.yaml`; every field is described in
# missions/README.md.
name: demo
description: Three multicopters, wedge formation, followers swap sides, then land.

origin:            # PX4 SITL's default home (Zurich); the local frame's (0, 0, 0)
  lat: 47.397742
  lon: 8.545594
  alt: 488.0       # m AMSL of the origin (the ground)

vehicles:          # id = MAVLink system id (PX4 SITL instance i has id i+1)
  - id: 1
    role: leader
    priority: 3.0            # higher has right of way when avoiding
    start: [0.0, 0.0, 0.0]   # on the ground at the origin
  - id: 2
    priority: 2.0
    start: [-8.0, 8.0, 0.0]  # behind and to the right: its wedge slot
  - id: 3
    priority: 1.0
    start: [-8.0, -8.0, 0.0] # behind and to the left

formation:
  leader: 1                  # vehicle 1 flies the route; the others keep their slots
  shape: wedge               # slots 8 m back and 8 m to each side of the leader
  spacing: 8.0
  topology: bidirectional_leader_follower
  changes:
    # once the leader has passed waypoint 0 the followers trade sides: both cross behind the
    # leader at the same moment, which only works with collision avoidance on
    - at_waypoint: 0
      shape: custom
      offsets:
        2: [-8.0, -8.0, 0.0]   # vehicle 2 goes left
        3: [-8.0, 8.0, 0.0]    # vehicle 3 goes right

route:
  speed: 4.0                 # m/s cruise (a follower needs spare speed to catch up: max is 12)
  waypoints:
    - pos: [30.0, 0.0, 10.0]
    - pos: [80.0, 0.0, 10.0]
      acceptance_radius: 2.0
    - pos: [80.0, 30.0, 10.0]
      hold: 2.0              # s hovering here before landing

geofence:                    # PX4 geofence: keep everybody in this box, 30 m ceiling
  inclusion:
    - polygon: [[-20.0, -25.0], [105.0, -25.0], [105.0, 60.0], [-20.0, 60.0]]
  max_alt: 30.0
  action: hold

guidance:
  law: vvf                   # velocity vector field (velocity-vector-field-anti-collision.txt)
  rate_hz: 20.0
  params:                    # the paper's distances are for 100 m spacing: scaled down 10x
    s1: 10.0                 # m: the leader brakes onto a waypoint inside this
    sm: 30.0                 # m: waypoint detection distance
    d_tmax: 5.0              # m: follower traction saturates beyond this slot error
    r_max: 10.0              # m: threat radius, avoidance acts inside it
    b1: 3.0                  # m: warning radius between drones
    b2: 3.0                  # m: warning radius around the leader

safety:
  collision_radius: 1.0      # closer than this counts as a collision
  warning_radius: 3.0
  min_separation: 4.0        # formation slots must be at least this far apart

takeoff_altitude: 10.0
end_action: land
duration: 60.0               # s of simulated time
