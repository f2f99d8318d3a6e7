#!/usr/bin/env bash
# Installs m3p's build and run dependencies from Debian 12 packages. Idempotent; needs root (runs
# itself through sudo when started as another user). Debian's OMPL CMake config names the Boost
# libraries below without depending on them, so they are listed explicitly.
set -euo pipefail

packages=(
  build-essential cmake git
  libeigen3-dev libompl-dev libtbb-dev libceres-dev libbenchmark-dev libgtest-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libcairo2-dev pkg-config fonts-dejavu-core
  libsqlite3-dev sqlite3
  python3 python3-matplotlib python3-numpy python3-scipy
  ompl-demos chromium
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-debian: all ${#packages[@]} packages already installed"
  exit 0
fi

as_root=()
if [ "$(id -u)" -ne 0 ]; then as_root=(sudo); fi
echo "setup-debian: installing ${missing[*]}"
"${as_root[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
