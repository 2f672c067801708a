# Drone light-show transition with the consensus-aware APF (drone-show-consensus-apf.txt).
#
# The article's illustrative case: "switching from a tight globe to a rapidly expanding ring.
# Drones start in close proximity (near d_min) and must move outward quickly without
# colliding", with "a drone [that] were to malfunction and stop mid-air" in the way.
#
# Setup (ours; the article gives no numbers beyond 1.5-3 m spacing):
# - 30 show drones on a Fibonacci sphere of radius 3 m (nearest slots 1.69 m apart) centred
#   20 m above the origin, around a virtual leader fixed in place (no route waypoints);
# - at t = 5 s every drone gets a new custom offset on a horizontal ring of radius 12 m
#   (slots 2.51 m apart), ring slot chosen by the drone's azimuth so paths fan out;
# - drone 31 has stalled (health 0, stalled_at 0 s) 7 m north of the centre, right between
#   drones 11 and 24 and their ring slots; the law treats it as an obstacle with the
#   closing-speed gain kappa(V_o) = exp(-1/V_o).
# - a geofence (circle of 20 m, 5..40 m height) whose walls the law repels from.
# Positions are [north, east, up] m; offsets [forward, right, up] m (heading 0 = north).
name: show_sphere_ring
description: >-
  Light-show transition, tight sphere (30 drones, 1.7 m spacing) expanding to a 12 m ring
  (2.5 m spacing) around a fixed virtual leader, with a stalled drone in the path.
duration: 30.0
seed: 0
guidance:
  law: show_apf
  rate_hz: 20.0          # the article's collision-avoidance layer runs at 10-50 Hz
  params:                # the law's defaults, spelt out (see docs/guidance/show_apf.md)
    k: 1.0               # k_ij, attraction gain (consensus form), 1/s
    b: 20.0              # b, repulsive magnitude
    c: 0.25              # c, barrier length scale, m
    d_min: 1.0           # d_min, absolute minimum distance between drones, m
    d_max: 3.0           # d_max, range of inter-drone influence, m
    b_o: 20.0            # obstacle barrier magnitude
    c_o: 0.35            # obstacle barrier length scale, m
    d_min_o: 0.5         # minimum distance to an obstacle surface, m
    d_max_o: 4.0         # obstacle influence range, m
    stalled_radius: 0.5  # a stalled drone is a 0.5 m sphere
    nominal_speed: 3.0   # cap of the pre-planned (nominal) velocity, m/s
safety:
  collision_radius: 0.5  # small show drones: closer than 0.5 m centre to centre is contact
  warning_radius: 1.0    # = d_min
  min_separation: 1.5    # the article's lower spacing bound, checked between slots
geofence:
  inclusion:
    - circle: {center: [0.0, 0.0], radius: 20.0}
  min_alt: 5.0
  max_alt: 40.0
  action: hold
route:
  start: [0.0, 0.0, 20.0]   # the virtual leader, fixed here (no waypoints)
  start_heading: 0.0
  waypoints: []
formation:
  leader: virtual
  shape: custom
  topology: all_to_all      # N_i = every drone within d_max, a_ij = 1
  offsets:                  # the sphere
    1: [0.278, -0.716, 2.900]
    2: [-1.173, 0.579, 2.700]
    3: [1.592, 0.464, 2.500]
    4: [-1.000, -1.646, 2.300]
    5: [-0.417, 2.102, 2.100]
    6: [1.871, -1.374, 1.900]
    7: [-2.457, -0.267, 1.700]
    8: [1.715, 1.952, 1.500]
    9: [0.056, -2.703, 1.300]
    10: [-1.927, 2.019, 1.100]
    11: [2.855, -0.191, 0.900]
    12: [-2.278, -1.822, 0.700]
    13: [0.455, 2.923, 0.500]
    14: [1.654, -2.485, 0.300]
    15: [-2.911, 0.718, 0.100]
    16: [2.632, 1.437, -0.100]
    17: [-0.966, -2.824, -0.300]
    18: [-1.185, 2.710, -0.500]
    19: [2.667, -1.182, -0.700]
    20: [-2.712, -0.913, -0.900]
    21: [1.349, 2.443, -1.100]
    22: [0.635, -2.628, -1.300]
    23: [-2.156, 1.450, -1.500]
    24: [2.444, 0.368, -1.700]
    25: [-1.459, -1.806, -1.900]
    26: [-0.133, 2.138, -2.100]
    27: [1.387, -1.337, -2.300]
    28: [-1.658, 0.042, -2.500]
    29: [0.986, 0.858, -2.700]
    30: [-0.087, -0.763, -2.900]
    31: [7.000, 0.000, 0.000]   # the stalled drone keeps its place
  changes:
    - at_time: 5.0          # the transition: every drone to its ring slot
      offsets:
        1: [4.881, -10.963, 0.000]
        2: [-10.392, 6.000, 0.000]
        3: [11.413, 3.708, 0.000]
        4: [-7.053, -9.708, 0.000]
        5: [-2.495, 11.738, 0.000]
        6: [10.392, -6.000, 0.000]
        7: [-11.934, -1.254, 0.000]
        8: [7.053, 9.708, 0.000]
        9: [-0.000, -12.000, 0.000]
        10: [-7.053, 9.708, 0.000]
        11: [11.934, -1.254, 0.000]
        12: [-10.392, -6.000, 0.000]
        13: [2.495, 11.738, 0.000]
        14: [7.053, -9.708, 0.000]
        15: [-11.413, 3.708, 0.000]
        16: [10.392, 6.000, 0.000]
        17: [-4.881, -10.963, 0.000]
        18: [-4.881, 10.963, 0.000]
        19: [11.413, -3.708, 0.000]
        20: [-11.413, -3.708, 0.000]
        21: [4.881, 10.963, 0.000]
        22: [2.495, -11.738, 0.000]
        23: [-8.918, 8.030, 0.000]
        24: [11.934, 1.254, 0.000]
        25: [-8.918, -8.030, 0.000]
        26: [0.000, 12.000, 0.000]
        27: [8.918, -8.030, 0.000]
        28: [-11.934, 1.254, 0.000]
        29: [8.918, 8.030, 0.000]
        30: [-2.495, -11.738, 0.000]
        31: [7.000, 0.000, 0.000]
vehicles:
  - {id: 1, start: [0.278, -0.716, 22.900]}
  - {id: 2, start: [-1.173, 0.579, 22.700]}
  - {id: 3, start: [1.592, 0.464, 22.500]}
  - {id: 4, start: [-1.000, -1.646, 22.300]}
  - {id: 5, start: [-0.417, 2.102, 22.100]}
  - {id: 6, start: [1.871, -1.374, 21.900]}
  - {id: 7, start: [-2.457, -0.267, 21.700]}
  - {id: 8, start: [1.715, 1.952, 21.500]}
  - {id: 9, start: [0.056, -2.703, 21.300]}
  - {id: 10, start: [-1.927, 2.019, 21.100]}
  - {id: 11, start: [2.855, -0.191, 20.900]}
  - {id: 12, start: [-2.278, -1.822, 20.700]}
  - {id: 13, start: [0.455, 2.923, 20.500]}
  - {id: 14, start: [1.654, -2.485, 20.300]}
  - {id: 15, start: [-2.911, 0.718, 20.100]}
  - {id: 16, start: [2.632, 1.437, 19.900]}
  - {id: 17, start: [-0.966, -2.824, 19.700]}
  - {id: 18, start: [-1.185, 2.710, 19.500]}
  - {id: 19, start: [2.667, -1.182, 19.300]}
  - {id: 20, start: [-2.712, -0.913, 19.100]}
  - {id: 21, start: [1.349, 2.443, 18.900]}
  - {id: 22, start: [0.635, -2.628, 18.700]}
  - {id: 23, start: [-2.156, 1.450, 18.500]}
  - {id: 24, start: [2.444, 0.368, 18.300]}
  - {id: 25, start: [-1.459, -1.806, 18.100]}
  - {id: 26, start: [-0.133, 2.138, 17.900]}
  - {id: 27, start: [1.387, -1.337, 17.700]}
  - {id: 28, start: [-1.658, 0.042, 17.500]}
  - {id: 29, start: [0.986, 0.858, 17.300]}
  - {id: 30, start: [-0.087, -0.763, 17.100]}
  - id: 31                  # the stalled drone, in the path of drones 11 and 24
    start: [7.000, 0.000, 20.000]
    stalled_at: 0.0
    health: 0.0
reference:
  paper: drone-show-consensus-apf.txt
  experiment: >-
    Globe-to-ring light-show transition at 1.5-3 m spacing with a stalled drone in the path
    (the article's conceptual illustration; no numbers given for the setup).
  claims:
    collisions: 0                       # "Safety (Zero Collisions)"
    min_separation_m: "> d_min"         # the barrier is "virtually impassable" at d_min
    formation_accuracy: "reported"      # steady-state accuracy from the attraction term
