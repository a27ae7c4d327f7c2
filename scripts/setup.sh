#!/usr/bin/env bash
# Installs every Debian package r2r needs to build, test and plot. Idempotent:
# packages already present are left as they are. Run as root (or with sudo).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libsundials-dev libnlopt-dev libnlopt-cxx-dev libceres-dev
  libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libsystemd-dev systemd zlib1g-dev gnuplot-nox file python3
  clang-14 libclang-rt-14-dev llvm-14
  # r2r-sim export (HDF5 C API) and its read-back test (h5py, pandas from Debian's python3); the Debian package
  # build and smoke test (cpack: dpkg-shlibdeps; scripts/deb-test.sh).
  libhdf5-dev python3-h5py python3-pandas dpkg-dev
  # the machine's wake-up latency beside r2rd's deadline bench (cyclictest: scripts/latency-floor.sh).
  rt-tests
  # r2rd's Prometheus endpoint (daemon.metrics.listen) and the client of its test (scripts/prometheus-test.sh
  # installs the prometheus package itself, with its service kept from starting).
  libmicrohttpd-dev curl
  # the manual pages, made from each program's --help (cmake/R2RInstallManPages.cmake); the packages' check.
  help2man lintian
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null; then
    echo "setup: missing packages (${missing[*]}) and not root: run this script as root" >&2
    exit 1
  fi
  SUDO="sudo"
fi
echo "setup: installing ${missing[*]}"
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
