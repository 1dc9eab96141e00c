#!/bin/sh
# Installs the Debian 12 packages GestureXL builds against, only if something is missing.
set -e
PKGS="build-essential cmake pkg-config libeigen3-dev catch2 libopenblas-dev libbenchmark-dev \
libsndfile1-dev libsoxr-dev nlohmann-json3-dev libfasttext-dev fasttext \
espeak-ng python3-numpy libopenblas0-openmp libzip-dev libaubio-dev"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "installing:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q $missing
fi
