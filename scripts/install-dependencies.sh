#!/usr/bin/env bash
# Installs the Debian packages the project builds with, only those that are missing.
# Runs apt-get through sudo when not root. Used by both README commands.
set -euo pipefail

packages=(
  cmake g++ make            # toolchain
  libcgal-dev               # CGAL 5.5 (brings libgmp-dev, libmpfr-dev, libboost-dev)
  libeigen3-dev             # Eigen 3.4
  libtbb-dev                # oneTBB 2021
  libboost-dev              # Boost 1.74 (graph, property maps)
  catch2                    # Catch2 v2 test framework
  zlib1g-dev                # PNG output of tools/render_points (figures of the manual)
  libcgal-demo              # CGAL's data set: meshes and real scans used by the demo and tests
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "[deps] all packages present"
  exit 0
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "[deps] need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo_cmd=(sudo)
fi
echo "[deps] installing: ${missing[*]}"
"${sudo_cmd[@]}" apt-get update -qq
# --no-install-recommends: libcgal-demo would otherwise pull in Qt and a desktop stack.
DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
