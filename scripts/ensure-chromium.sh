#!/usr/bin/env bash
# Installs Debian's Chromium for the browser tests when it is missing (never `playwright install`:
# it downloads a browser build, which this network refuses).
set -eu
[ -x /usr/lib/chromium/chromium ] && exit 0
if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
echo "Installing Debian's chromium for the browser tests..."
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
