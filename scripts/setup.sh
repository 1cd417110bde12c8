#!/usr/bin/env bash
# Installs the system packages plenosim needs, when missing (idempotent):
#   libembree-dev  Embree ray tracing kernels (Debian 12: 3.13.5; Debian 13: 4.x)
#   libclang-dev   libclang for bindgen (generates the Rust bindings of ffi/plenosim_embree.h)
#   pkg-config, libfontconfig1-dev, fonts-dejavu-core   text in PNG plots (plotters)
# Uses sudo when not run as root. Prints nothing but a short status line when all is present.
set -euo pipefail

packages=(libembree-dev libclang-dev pkg-config libfontconfig1-dev fonts-dejavu-core)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: system packages present (${packages[*]})"
  exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
  echo "setup: missing packages ${missing[*]}, and apt-get is not available: install them by hand" >&2
  exit 1
fi

sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then
    sudo_cmd=(sudo)
  else
    echo "setup: need root (or sudo) to install ${missing[*]}" >&2
    exit 1
  fi
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
