# broken: a connection string with a scheme we do not speak
# expect: vehicles[1].connection | unknown scheme 'udp'
name: bad_connection
vehicles:
  - {id: 1, role: leader, start: [0.0, 0.0, 0.0]}
  - {id: 2, connection: 'udp://127.0.0.1:14541', start: [-6.0, 6.0, 0.0]}
  - {id: 3, start: [-6.0, -6.0, 0.0]}
formation:
  leader: 1
  shape: wedge
  spacing: 6.0
route:
  speed: 4.0
  waypoints:
    - pos: [30.0, 0.0, 10.0]
    - pos: [60.0, 0.0, 10.0]
geofence:
  inclusion:
    - polygon: [[-20.0, -30.0], [100.0, -30.0], [100.0, 30.0], [-20.0, 30.0]]
  max_alt: 40.0
guidance:
  law: vvf
  params: {s1: 10.0, sm: 30.0, d_tmax: 5.0, r_max: 8.0, b1: 2.0, b2: 2.0}
safety:
  min_separation: 4.0
