#!/usr/bin/env bash
# Installs the Debian packages evmocap builds and tests with. Idempotent: when everything is
# already installed it only checks, which takes well under a second.
set -euo pipefail

packages=(
  cmake ninja-build g++ pkg-config clang-format
  clang libclang-rt-14-dev            # the sanitizer build and libFuzzer
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  liblz4-dev libzstd-dev libbz2-dev libflatbuffers-dev flatbuffers-compiler
  libsqlite3-dev libpugixml-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libopencv-dev                       # drawing (imgproc) and pose (calib3d)
  libceres-dev                        # the pose smoother
  libnlopt-cxx-dev                    # the planner (SLSQP)
  libdlib-dev libnanoflann-dev        # assignment (Hungarian) and IDTrack's k-d tree
  libtorch-dev                        # the CNN detector and its training
  libpng-dev                          # PNG pictures
  libavcodec-dev libavformat-dev libavutil-dev libswscale-dev   # MP4 videos
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done
if ((${#missing[@]} == 0)); then
  exit 0
fi

sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
echo "installing: ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
