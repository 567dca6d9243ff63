#!/usr/bin/env bash
# Installs triax's build and test dependencies from Debian's packages (Slurm and munge for
# the one-node test cluster of the `slurm` tests included). Idempotent:
# a machine that has them all returns at once without touching apt.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build pkg-config ccache
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  libeigen3-dev libsqlite3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev libssl-dev
  gnuplot-nox sqlite3 python3-pandas  # pandas: the CLI e2e test reads every --json and SQL view
  clang  # the spec/campaign fuzz target (libFuzzer): deploy/fuzz.sh
  zlib1g-dev libcpp-httplib-dev libbrotli-dev
  python3-vtk9 python3-numpy chromium chromium-driver python3-selenium xvfb xauth openssl
  slurmctld slurmd slurm-client munge
  python3-grpcio python3-protobuf python3-matplotlib  # the Python client (client/python) and its example
)

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get -o DPkg::Lock::Timeout=900 update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=900 install -y -qq \
  --no-install-recommends "${missing[@]}"
