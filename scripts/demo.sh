#!/usr/bin/env bash
# The main job (README command 1): installs what is missing, builds host-release, and runs the
# embedded default. Until the tracking and mapping pipelines land this is the inference-core
# round trip: build, calibrate and quantize a DeepTAM-shaped block, write and map .dtq files,
# run float32 and int8 in exact arenas, print accuracy and speed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset host-release >/dev/null
cmake --build --preset host-release -j "${JOBS:-$(nproc)}" --target deeptam_cli
./build/host-release/deeptam demo --out build/host-release/demo
./build/host-release/deeptam info build/host-release/demo/demo_int8.dtq
