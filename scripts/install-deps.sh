#!/bin/sh
# Installs the Debian 12 packages GestureXL builds against, only if something is missing, then the viewer's npm
# packages (three.js, playwright-core) from viewer/package-lock.json when viewer/node_modules is missing or stale.
set -e
cd "$(dirname "$0")/.."
PKGS="build-essential cmake pkg-config libeigen3-dev catch2 libopenblas-dev libbenchmark-dev \
libsndfile1-dev libsoxr-dev nlohmann-json3-dev libfasttext-dev fasttext \
espeak-ng python3-numpy libopenblas0-openmp libcairo2-dev ffmpeg chromium libzip-dev libaubio-dev"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
# node and npm by command: another nodejs build (which bundles npm) counts as installed.
command -v node >/dev/null 2>&1 || missing="$missing nodejs"
command -v npm >/dev/null 2>&1 || missing="$missing npm"
if [ -n "$missing" ]; then
  echo "installing:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q $missing
fi
if [ ! -f viewer/node_modules/.package-lock.json ] || [ viewer/package-lock.json -nt viewer/node_modules/.package-lock.json ]; then
  echo "installing viewer/node_modules (npm ci)"
  (cd viewer && npm ci --no-audit --no-fund)
fi
