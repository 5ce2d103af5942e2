#!/usr/bin/env bash
# Installs the Debian packages aerotri needs (QGIS 3.22, its Python, Xvfb, numpy/scipy/pyproj,
# Chromium and PIL for looking at reports, matplotlib for bench/ortho_orthority.py's figure).
# Idempotent; does nothing when all are there.
set -euo pipefail
pkgs=(qgis python3-qgis qgis-providers xvfb xauth chromium python3-venv python3-pip python3-numpy
      python3-scipy python3-pyproj python3-matplotlib python3-pil python3-geographiclib python3-gdal gdal-bin
      python3-opencv)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing Debian packages: ${missing[*]}" >&2
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" </dev/null
