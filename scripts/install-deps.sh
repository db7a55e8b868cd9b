#!/usr/bin/env bash
# Installs the Debian 12 packages ferret builds, tests and runs with. The one list of them:
# CI, the README and docker/Dockerfile all call this script.
#
#   scripts/install-deps.sh           install what is missing (needs root or sudo)
#   scripts/install-deps.sh --check   only report what is missing; exit 1 if anything is
#   scripts/install-deps.sh --list    print the package list and exit
#
# Idempotent and non-interactive: with everything present it changes nothing and runs no
# apt-get at all; otherwise it runs `apt-get update` once, then one `apt-get install`.
set -euo pipefail

packages=(
  # toolchain
  g++ cmake ninja-build ccache pkg-config git ca-certificates
  # wire API and service
  libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler
  # numerics, logging, flags, config, serialisation
  libeigen3-dev libspdlog-dev libfmt-dev libabsl-dev libcli11-dev libyaml-cpp-dev
  nlohmann-json3-dev libsqlite3-dev libzstd-dev libssl-dev
  # the PostgreSQL session store, and the throw-away server its tests start
  libpqxx-dev postgresql-15
  # the proxy in front of ferretd replicas (docker/haproxy.cfg) and its failover test
  haproxy
  # the Prometheus endpoint (ferretd --metrics-listen); promtool checks its output in a test
  prometheus-cpp-dev prometheus
  # perception
  libpcl-dev libopencv-dev
  # the ROS 1 bridge (client/ros): roscpp, actionlib, tf2, message_filters, cv_bridge, the
  # message definitions gencpp reads, rosbag (writing bags needs the ROS 2 class_loader,
  # rcpputils, rcutils and ament_index headers that Debian's rosbag_storage includes), and
  # the master and player its test starts
  ros-core libroscpp-dev libactionlib-dev libtf2-ros-dev libmessage-filters-dev
  libcv-bridge-dev libsensor-msgs-dev libgeometry-msgs-dev libstd-msgs-dev
  libactionlib-msgs-dev libvisualization-msgs-dev libtf2-msgs-dev librosbag-dev
  librosbag-storage-dev libclass-loader-dev librcpputils-dev librcutils-dev
  libament-index-cpp-dev python3-genmsg python3-gencpp python3-genpy ros-std-msgs
  ros-geometry-msgs ros-sensor-msgs ros-actionlib-msgs python3-rosbag
  # ... and for executives and goal senders in Python (rospy, actionlib, the messages)
  python3-rospy python3-actionlib python3-actionlib-msgs python3-std-msgs python3-geometry-msgs
  python3-sensor-msgs
  # tests and benchmarks
  libgtest-dev libgmock-dev libbenchmark-dev
  # ferret-bench plots
  python3-matplotlib
  # the Python client (client/python): its stubs, its tests, pip install into a venv offline
  python3-grpcio python3-grpc-tools python3-numpy python3-pytest python3-venv python3-pip
  python3-setuptools python3-wheel
  # writes the constant YOLOv5-shaped model the semantic detector's tests load
  python3-onnx
  # the operator CLI test drives a terminal
  tmux
  # the TLS test makes its certificate
  openssl
  # formatting and static checks (clang: the thread-safety analysis of the annotated locks)
  clang-format clang-tidy clang
  # libFuzzer and the sanitizer runtimes for clang 14 (scripts/fuzz.sh)
  libclang-rt-14-dev
)

mode=install
case "${1:-}" in
  --check) mode=check ;;
  --list) printf '%s\n' "${packages[@]}"; exit 0 ;;
  "") ;;
  *) echo "usage: $0 [--check|--list]" >&2; exit 2 ;;
esac

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$mode" = check ]; then
  echo "install-deps: missing: ${missing[*]}"
  exit 1
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: run as root or install sudo" >&2; exit 1; }
  sudo=(sudo)
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
