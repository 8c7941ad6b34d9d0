#!/usr/bin/env bash
# Installs what ntsu needs to build and test, from Debian 12 packages (run as root).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(
  build-essential cmake pkg-config git python3
  libsundials-dev      # CVODE
  libeigen3-dev        # small dense linear algebra of the equations of motion
  libgsl-dev           # gsl_odeiv2 cross-check integrator, quadrature in tests
  libfftw3-dev         # roughness/heterogeneity synthesis, amplitude spectra
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev
  libssl-dev           # SHA-256 of the reference files (OpenSSL)
  libtbb-dev           # oneTBB: the one job pool (sweeps, fits, grids)
  libopenmpi-dev openmpi-bin   # MPI-distributed sweeps (mpirun -n N ntsu doe); optional: NTSU_MPI
  libgtest-dev         # tests
  gnuplot-nox          # ntsu plot (PNG through cairo, SVG)
  pybind11-dev python3-dev python3-numpy   # the Python module ntsu
  python3-pytest       # its tests
  python3-matplotlib   # examples/python_study.py
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
echo "ntsu dependencies installed."
