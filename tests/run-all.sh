#!/usr/bin/env bash
# The project's test command (README "Quick start"): every test, on a fresh machine.
#
# 1. The whole crate (library, CLI, integration tests, doctests) at its default features.
# 2. The pure physics alone, without the CLI edge (--no-default-features): it must build and
#    pass its tests with no ROS, MCAP, plotting or terminal code.
set -euo pipefail
cd "$(dirname "$0")/.."

# Python peers for the bag interop test (tests/bag_interop.rs): mcap, mcap-ros2-support, rosbags.
echo "== python peers (.venv-interop)"
python3 -m venv .venv-interop && .venv-interop/bin/pip install -q -r tests/interop/requirements.txt
export GEARBOX_SIM_PYTHON="$PWD/.venv-interop/bin/python"

echo "== cargo test (default features)"
cargo test --locked

echo "== cargo test --no-default-features --lib (pure physics alone)"
cargo test --locked --no-default-features --lib
