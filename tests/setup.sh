#!/usr/bin/env bash
# Installs what the tests need besides the Rust toolchain: the outside references they check
# against. Idempotent: a second run only verifies. Fails loudly when something cannot be had.
#   Debian: liburdfdom-tools (check_urdf, the ROS URDF parser), fonts-dejavu-core (plots),
#   iproute2 (ip), nftables (nft)
#   PyPI, in .venv/: pin (Pinocchio), numpy, rosbags, mcap, cyclonedds, websockets, and the C++ headers of
#   the Pinocchio bench
set -euo pipefail
cd "$(dirname "$0")/.."

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: ERROR: %s\n' "$*" >&2; exit 1; }

as_root() {
  if [ "$(id -u)" -eq 0 ]; then "$@"
  elif command -v sudo >/dev/null 2>&1; then sudo "$@"
  else die "need root to run: $* (install it by hand, then rerun)"; fi
}

apt_updated=0
apt_install() {
  if [ "$apt_updated" -eq 0 ]; then
    as_root apt-get update -qq || die "apt-get update failed"
    apt_updated=1
  fi
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq "$@" >/dev/null || die "apt-get install $* failed"
}

command -v cargo >/dev/null 2>&1 || die "cargo not found: install the Rust toolchain (rustup)"

if [ ! -x /usr/bin/check_urdf ]; then
  say "installing Debian liburdfdom-tools (check_urdf)"
  apt_install liburdfdom-tools
fi
[ -x /usr/bin/check_urdf ] || die "check_urdf still missing after installing liburdfdom-tools"

# The report's plots need a TrueType font for their text (nodes/report/src/font.rs).
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  say "installing Debian fonts-dejavu-core (the plots' font)"
  apt_install fonts-dejavu-core
fi

# tests/ros2_interop.rs sets up a private network namespace with `ip` and `unshare`.
if ! command -v ip >/dev/null 2>&1; then
  say "installing Debian iproute2 (ip, for the loopback-only test's network namespace)"
  apt_install iproute2
fi
command -v unshare >/dev/null 2>&1 || apt_install util-linux
# tests/two_hosts.rs drops a fraction of the packets on its veth link with an nftables rule.
if ! command -v nft >/dev/null 2>&1 && [ ! -x /usr/sbin/nft ]; then
  say "installing Debian nftables (nft, for the two-host test's packet loss)"
  apt_install nftables
fi

py=${PYTHON:-python3}
command -v "$py" >/dev/null 2>&1 || die "$py not found: install Python 3.10 or newer"
if [ ! -x .venv/bin/python ]; then
  say "creating .venv"
  if ! "$py" -m venv .venv 2>/dev/null; then
    rm -rf .venv
    say "python venv module missing; installing python3-venv"
    apt_install python3-venv
    "$py" -m venv .venv || die "cannot create .venv"
  fi
fi
# Reinstall when tests/python/requirements.txt changed since the last install.
want=$(sha256sum tests/python/requirements.txt | cut -d' ' -f1)
if [ "$(cat .venv/requirements.sha256 2>/dev/null)" != "$want" ]; then
  say "installing tests/python/requirements.txt into .venv"
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -r tests/python/requirements.txt || die "pip install failed"
  echo "$want" > .venv/requirements.sha256
fi
.venv/bin/python -c 'import pinocchio, numpy, rosbags, mcap, mcap_ros2, cyclonedds.domain, websockets.sync.client; print("setup: pinocchio", pinocchio.__version__, "rosbags, mcap, cyclonedds, websockets ok")' \
  || die "the Python references do not import"
say "ready"
