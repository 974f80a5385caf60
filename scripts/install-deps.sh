#!/usr/bin/env bash
# Installs the Debian packages mhslide's build, tests, figures and peer benchmark need.
# Idempotent: packages already present are skipped; nothing is downloaded when all are there.
# Usage (as root): scripts/install-deps.sh
set -euo pipefail
pkgs=(
  cmake g++ make pkg-config
  libeigen3-dev            # small vectors, sparse pressure solver
  libhdf5-dev hdf5-tools   # state files
  libcli11-dev             # options, --help, TOML case files
  libsundials-dev          # CVODE reference solutions in verification tests
  catch2                   # Catch2 v2 tests through ctest
  gnuplot-nox              # figures
  lammps liggghts openmpi-bin  # peer benchmark (make -f Makefile.cases bench)
  python3-h5py python3-scipy python3-numpy  # acceptance checks and small helpers
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: need root to install ${missing[*]} (run: sudo $0)" >&2
  exit 2
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq || true
apt-get install -y -qq --no-install-recommends "${missing[@]}"
