#!/usr/bin/env bash
# The README's main command: installs missing system packages, then runs plenosim's built-in demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release --locked -- "$@"
