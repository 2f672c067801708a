# broken: custom offsets keyed by a name, not an id
# expect: formation.offsets.bob | must be a vehicle id
name: offsets_bad_key
vehicles:
  - {id: 1, role: leader, start: [0.0, 0.0, 0.0]}
  - {id: 2, start: [-6.0, 6.0, 0.0]}
  - {id: 3, start: [-6.0, -6.0, 0.0]}
formation:
  leader: 1
  shape: wedge
  spacing: 6.0
  offsets: {bob: [-6.0, 6.0, 0.0]}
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
