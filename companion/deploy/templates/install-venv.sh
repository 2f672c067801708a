#!/usr/bin/env bash
# Install the agent into INSTALL_DIR/venvs/<lock hash> from this bundle's wheelhouse only
# (no package index: --no-index --require-hashes), then point INSTALL_DIR/venv at it.
# The same bundle gives the same venv: a rerun finds it complete and changes nothing.
# Usage: ./install-venv.sh [--no-compile] INSTALL_DIR   (install.sh calls it; PYTHON=python3)
#   --no-compile skips byte-compiling (a faster install for tests; the agent then starts slower,
#   as ProtectSystem=strict keeps it from writing .pyc files itself).
set -euo pipefail
HERE="$$(cd "$$(dirname "$$0")" && pwd)"
COMPILE=--compile
if [ "$${1:-}" = "--no-compile" ]; then COMPILE=--no-compile; shift; fi
TARGET="$${1:?usage: install-venv.sh [--no-compile] INSTALL_DIR}"
PYTHON="$${PYTHON:-python3}"
WANT_PLATFORM=$platform
WANT_PYTHON=$python
WHEELS="$$HERE/wheelhouse"
LOCK="$$WHEELS/requirements.lock"

fail() { echo "install-venv.sh: $$*" >&2; exit 1; }
[ -f "$$LOCK" ] || fail "$$LOCK is missing: render the bundle with its wheelhouse (companion deploy render, without --no-wheels)"
have_platform="$$(uname -m)"
[ "$$have_platform" = "$$WANT_PLATFORM" ] || fail "this bundle's wheels are for $$WANT_PLATFORM, this machine is $$have_platform (add it to fleet.platforms / set the vehicle's platform)"
have_python="$$("$$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
[ "$$have_python" = "$$WANT_PYTHON" ] || fail "this bundle's wheels are for Python $$WANT_PYTHON, $$PYTHON is $$have_python (set fleet.python and re-render)"

# pip must see nothing but the wheelhouse: no config file, no index, no extra find-links
while IFS='=' read -r name _; do
  case "$$name" in PIP_*) unset "$$name" ;; esac
done < <(env)
export PIP_CONFIG_FILE=/dev/null PIP_NO_INPUT=1 PIP_DISABLE_PIP_VERSION_CHECK=1

hash="$$(sha256sum "$$LOCK" | cut -c1-16)"
dest="$$TARGET/venvs/$$hash"
if [ -f "$$dest/.installed" ]; then
  echo "install-venv.sh: $$dest is already installed from this lock"
else
  rm -rf "$$dest"
  mkdir -p "$$TARGET/venvs"
  "$$PYTHON" -m venv "$$dest"
  "$$dest/bin/python" -m pip install --quiet --no-index --find-links "$$WHEELS" \
    --require-hashes --only-binary=:all: --no-cache-dir "$$COMPILE" -r "$$LOCK"
  "$$dest/bin/python" -m pip check
  cp "$$LOCK" "$$dest/.installed"
fi
# switch INSTALL_DIR/venv to it in one rename (an old plain venv folder is kept aside)
if [ -d "$$TARGET/venv" ] && [ ! -L "$$TARGET/venv" ]; then
  mv "$$TARGET/venv" "$$TARGET/venv.old.$$(date +%s)"
fi
ln -sfn "venvs/$$hash" "$$TARGET/venv.new"
mv -Tf "$$TARGET/venv.new" "$$TARGET/venv"
for old in "$$TARGET"/venvs/*; do
  [ "$$old" = "$$dest" ] || rm -rf "$$old"
done
echo "install-venv.sh: $$TARGET/venv -> venvs/$$hash"
