#!/usr/bin/env bash
# Installs m3p's build and run dependencies from Debian 12 packages. Idempotent; needs root (runs
# itself through sudo when started as another user). Debian's OMPL CMake config names the Boost
# libraries below without depending on them, so they are listed explicitly. The Slurm and munge
# packages are for tests/slurm_test.cpp, which starts a one-node cluster of its own: no service is
# started by this install (see policy-rc.d below). clang-14, its sanitizer runtimes, libFuzzer and llvm-14
# (llvm-symbolizer for readable reports) serve the sanitizer build and the fuzz targets of .ci/run
# (profiles/HARDENING.md). pybind11 and pandas serve the Python module (python/, profiles/PYTHON.md);
# strace lets .ci/install-check see that the installed m3p never touches the source or build tree.
set -euo pipefail

packages=(
  build-essential cmake git
  libeigen3-dev libompl-dev libtbb-dev libceres-dev libbenchmark-dev libgtest-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libcairo2-dev pkg-config fonts-dejavu-core
  libsqlite3-dev sqlite3 zlib1g-dev
  python3 python3-matplotlib python3-numpy python3-scipy python3-pytest
  python3-dev pybind11-dev python3-pybind11 python3-pandas strace
  ompl-demos chromium
  slurmctld slurmd slurm-client munge
  libmrpt-slam-dev
  clang-14 libclang-rt-14-dev libfuzzer-14-dev llvm-14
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

# Package scripts start their services at install time (munge's would leave munged running; the
# Slurm daemons' are skipped only for want of /etc/slurm/slurm.conf). policy-rc.d exit code 101
# ("action forbidden", invoke-rc.d(8)), which invoke-rc.d and deb-systemd-invoke obey, keeps every
# service stopped during this install; it is put in place only when the system has none (Docker's
# Debian images ship one that does the same) and removed afterwards.
policy=/usr/sbin/policy-rc.d
if [ ! -e "$policy" ]; then
  printf '#!/bin/sh\n# Written by m3p .ci/setup-debian.sh for the length of one install: no service starts.\nexit 101\n' |
    "${as_root[@]}" tee "$policy" >/dev/null
  "${as_root[@]}" chmod 755 "$policy"
  trap '"${as_root[@]}" rm -f "$policy"' EXIT
fi
"${as_root[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${as_root[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
