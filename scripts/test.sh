#!/usr/bin/env bash
# Runs every test of suspgpu: installs the Vulkan software driver (lavapipe) when it is missing
# and this shell may install packages, then the whole suite in the optimised test profile, then
# the benchmark once at a tiny size so that it cannot rot.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null
  else
    echo "note: no Vulkan software driver; install it (apt-get install mesa-vulkan-drivers) to run the GPU tests" >&2
  fi
fi
# Mesa wants a private runtime folder; give it one when the session has none.
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
  export XDG_RUNTIME_DIR
fi

log="$(mktemp)"
cargo test --release 2>&1 | tee "$log"
cargo run --release --quiet -- bench --scale 1 --dt 1e-2 --backend auto
if ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then scripts/gpu-check.sh --small; fi
# One closing line over every test binary.
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "summary: %d passed, %d failed\n", p, f }' "$log"
rm -f "$log"
