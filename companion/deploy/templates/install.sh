#!/usr/bin/env bash
# Install the formation companion agent for vehicle $vehicle_id on this companion computer.
# Idempotent: run it again after changing the bundle; it only replaces what differs.
# Offline: the agent and its dependencies come from ./wheelhouse, checked against their hashes.
# Usage: sudo ./install.sh            (from the bundle directory)
set -euo pipefail
HERE="$$(cd "$$(dirname "$$0")" && pwd)"
USER_NAME=$user
ALLOW_ROOT=$allow_root
INSTALL_DIR=$install_dir
CONFIG_DIR=$config_dir
LOG_DIR=$log_dir
STATE_DIR=$state_dir
KEY_FILE=$key_file
USE_ROUTER=$use_router

if [ "$$(id -u)" -ne 0 ]; then
  echo "install.sh: run as root (sudo ./install.sh)" >&2
  exit 1
fi
if [ "$$USER_NAME" = "root" ] && [ "$$ALLOW_ROOT" != "1" ]; then
  echo "install.sh: refusing to run the agent as root (set fleet.allow_root and re-render)" >&2
  exit 1
fi
if [ ! -f "$$HERE/$$KEY_FILE" ]; then
  echo "install.sh: $$HERE/$$KEY_FILE is missing: copy the whole bundle" >&2
  exit 1
fi

# 1. service user, in the serial group so it can open the UART
if ! id "$$USER_NAME" >/dev/null 2>&1; then
  useradd --system --home-dir "$$INSTALL_DIR" --shell /usr/sbin/nologin "$$USER_NAME"
fi
usermod -a -G dialout "$$USER_NAME"

# 2. the package in its own venv, offline, exactly the locked wheels
install -d -m 0755 "$$INSTALL_DIR"
"$$HERE/install-venv.sh" "$$INSTALL_DIR"

# 3. configuration, logs and the swarm key (0600, owned by the service user)
install -d -m 0755 "$$CONFIG_DIR"
install -m 0644 "$$HERE/agent.env" "$$CONFIG_DIR/agent.env"
install -m 0644 "$$HERE/mission.yaml" "$$CONFIG_DIR/mission.yaml"
install -m 0644 "$$HERE/README.md" "$$CONFIG_DIR/README.md"
install -d -m 0750 -o "$$USER_NAME" -g "$$USER_NAME" "$$LOG_DIR"
install -d -m 0700 -o "$$USER_NAME" -g "$$USER_NAME" "$$STATE_DIR"
install -m 0600 -o "$$USER_NAME" -g "$$USER_NAME" "$$HERE/$$KEY_FILE" "$$STATE_DIR/$$KEY_FILE"

# 4. mavlink-router (optional)
if [ "$$USE_ROUTER" = "1" ]; then
  install -d -m 0755 /etc/mavlink-router
  install -m 0644 "$$HERE/mavlink-router/main.conf" /etc/mavlink-router/main.conf
  if systemctl list-unit-files mavlink-router.service >/dev/null 2>&1; then
    systemctl enable mavlink-router.service
    systemctl restart mavlink-router.service
  else
    echo "install.sh: mavlink-router is not installed; install it, then rerun" >&2
  fi
fi

# 5. the agent's unit
install -m 0644 "$$HERE/companion-agent.service" /etc/systemd/system/companion-agent.service
systemctl daemon-reload
systemctl enable companion-agent.service
systemctl restart companion-agent.service
echo "companion-agent for vehicle $vehicle_id installed; check: systemctl status companion-agent"
