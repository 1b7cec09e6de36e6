#!/usr/bin/env bash
# Runs every test of suspgpu: installs the Vulkan software driver (lavapipe) when it is missing
# and this shell may install packages, then the whole suite in the optimised test profile, then
# the benchmark once at a tiny size so that it cannot rot, the GPU check on lavapipe at a small
# size, the shards of a small study on a one-node Slurm (Debian's slurm-wlm and munge, installed
# and started when the shell is root), then the Python package: a virtual environment in
# target/venv with maturin, numpy, pytest and pymoo from the package registry,
# `pip install ./python`, and its pytest suite.
#
# In CI (CI=true) a missing Python or Slurm component fails the run (also with
# SUSPGPU_REQUIRE_PYTHON=1 / SUSPGPU_REQUIRE_SLURM=1); elsewhere that part is skipped with a note.
set -euo pipefail
cd "$(dirname "$0")/.."

root_can_install() { [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; }
apt_updated=
apt_install() {
  [ -n "$apt_updated" ] || { apt-get update -qq; apt_updated=1; }
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
  if root_can_install; then
    apt_install mesa-vulkan-drivers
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
pylog="$(mktemp)"
trap 'rm -f "$log" "$pylog"' EXIT
cargo test --release 2>&1 | tee "$log"
cargo run --release --quiet -- bench --scale 1 --dt 1e-2 --backend auto
if ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then scripts/gpu-check.sh --small; fi
# Shards on a real Slurm (installed and started here when root; required in CI).
scripts/slurm-test.sh target/release/suspgpu

# The Python package.
require_python=
if [ "${CI:-}" = true ] || [ "${SUSPGPU_REQUIRE_PYTHON:-}" = 1 ]; then require_python=1; fi
py_status=0
python_missing() {
  if [ -n "$require_python" ]; then
    echo "error: $1 (required in CI or with SUSPGPU_REQUIRE_PYTHON=1)" >&2
    py_status=1
  else
    echo "note: SKIPPED the Python package's tests: $1" >&2
  fi
}
venv=target/venv
if [ ! -x "$venv/bin/python" ] && ! python3 -m venv "$venv" >/dev/null 2>&1; then
  rm -rf "$venv"
  if root_can_install; then
    apt_install python3 python3-venv
    python3 -m venv "$venv" || rm -rf "$venv"
  fi
fi
# maturin's Python entry point runs the `maturin` binary from PATH: the environment's first.
export PATH="$PWD/$venv/bin:$PATH"
if [ ! -x "$venv/bin/python" ]; then
  python_missing "no Python 3 with venv (apt-get install python3-venv)"
elif ! "$venv/bin/python" -m pip install -q --disable-pip-version-check maturin numpy pytest pymoo ||
  ! "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation ./python; then
  python_missing "could not install the Python package and its test tools"
else
  # Exit status 5 (no test collected) counts as a failure, like any other non-zero status.
  SUSPGPU_REQUIRE_PYTHON=1 SUSPGPU_BIN="$PWD/target/release/suspgpu" \
    "$venv/bin/python" -m pytest -q python/tests 2>&1 | tee "$pylog" || py_status=$?
  if [ "$py_status" -ne 0 ]; then
    echo "error: pytest exited with status $py_status" >&2
  fi
fi

# One closing line over every test binary and the pytest suite; a Python failure with no failed
# test in it (an install error, no test collected) counts as one.
awk -v cargo="$log" -v status="$py_status" '
  function add(line,   i, n, w) {
    n = split(line, w, /[ ,]+/)
    for (i = 1; i < n; i++) {
      if (w[i + 1] ~ /^passed/) p += w[i]
      if (w[i + 1] ~ /^(failed|error)/) f += w[i]
    }
  }
  FILENAME == cargo && /^test result:/ { add($0) }
  FILENAME != cargo && / in [0-9.]+s/ { before = f; add($0); py += f - before }
  END { if (status != 0 && py == 0) f += 1; printf "summary: %d passed, %d failed\n", p, f }
' "$log" "$pylog"
exit "$py_status"
