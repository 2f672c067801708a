# Example fleet: three PX4 multicopters, each with a Raspberry Pi wired to TELEM2.
# Render the bundles:   companion deploy render deploy/fleet.example.yaml --out out/bundles
# Check it only:        companion deploy check deploy/fleet.example.yaml
fleet:
  name: demo-fleet
  mission: ../missions/demo.yaml      # relative to this file; copied into every bundle
  swarm_port: 14600                   # UDP port the agents share vehicle states on
  ground_station:                     # optional: QGroundControl on the same network
    address: 10.42.0.100
    port: 14550
  watch:                              # optional: `companion watch` on the same laptop
    address: 10.42.0.100
    gcs_port: 14551                   # mavlink-router's second GCS endpoint: watch --gcs udpin://0.0.0.0:14551
    swarm_port: 14601                 # a ground peer of the swarm bus: watch --swarm udpin://0.0.0.0:14601
  log_dir: /var/log/companion         # plain absolute paths only (no spaces, quotes, '$', '%')
  user: companion                     # the service user; root is refused unless allow_root: true
  install_dir: /opt/companion
  config_dir: /etc/companion
  platforms: [aarch64]                # CPU of the companions: one offline wheelhouse each
  python: "3.11"                      # their python3 (Raspberry Pi OS / Debian 12: 3.11)
  use_mavlink_router: true            # bridge the UART to the agent and the GCS
  control_rate_hz: 20                 # setpoints per second (20 fits a 57600-baud radio)
  telemetry_rate: 0                   # MAV_1_RATE in B/s; 0 = half the link's capacity
  on_signal: hold                     # what the agent commands on SIGINT/SIGTERM: hold | land
  failsafes:
    offboard_loss_timeout: 1.0        # COM_OF_LOSS_T, s
    # offboard_loss_action: hold      # COM_OBL_RC_ACT; default: the mission's safety.offboard_loss_action
    datalink_loss_action: return      # NAV_DLL_ACT: disabled|hold|return|land|terminate
    datalink_loss_timeout: 10         # COM_DL_LOSS_T, s
    geofence_action: return           # GF_ACTION: none|warning|hold|return|terminate|land

vehicles:
  - id: 1                             # MAVLink system id (MAV_SYS_ID), 1..254, unique
    hostname: drone1
    address: 10.42.0.11               # companion's address on the swarm network: the swarm bus binds it
    serial: {device: /dev/ttyAMA0, baud: 921600}
    role: leader
    priority: 3
  - id: 2
    hostname: drone2
    address: 10.42.0.12
    serial: {device: /dev/ttyAMA0, baud: 921600}
    role: follower
    priority: 2
  - id: 3
    hostname: drone3
    address: 10.42.0.13
    serial: {device: /dev/ttyAMA0, baud: 921600}
    role: follower
    priority: 1
