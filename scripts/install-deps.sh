#!/usr/bin/env bash
# Installs surfmap's build and test dependencies on Debian 12 (run as root).
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends \
  build-essential cmake \
  libeigen3-dev libpcl-dev liboctomap-dev libcgal-dev libassimp-dev \
  liborocos-kdl-dev liburdfdom-dev libyaml-cpp-dev libcli11-dev \
  nlohmann-json3-dev libspdlog-dev libfmt-dev \
  libgtest-dev libgmock-dev libbenchmark-dev \
  gnuplot-nox >/dev/null
