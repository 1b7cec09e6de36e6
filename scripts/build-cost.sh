#!/usr/bin/env bash
# What building costs on this machine, from a cold target folder: wall time and peak memory of
# the release build (what `cargo run --release` starts with), then in the same folder the test
# build (`cargo test --release --no-run`, where the README's test command starts), the Python
# extension (`cargo build --release -p suspgpu-python`, what maturin runs), and the release
# rebuild after an edit of the CPU kernel (src/sim/kernel.rs touched).
#
# Each row says whether the stage compiled the library again (its rlib rewritten): after the
# release build the test build and the extension must reuse it (workspace-hack/Cargo.toml).
# Peak memory is given twice: the largest single process (GNU time's maximum resident set) with
# the crate of the largest rustc, and the largest sum over all rustc processes alive at once
# (sampled every 0.2 s), which is what runs a machine out of memory when cargo compiles two
# crates side by side.
#
#   scripts/build-cost.sh [--jobs N] [--keep DIR]
#
# Prints a Markdown table. Dependencies are fetched first, so the network is not timed. Needs
# GNU time (/usr/bin/time) and a Python 3 for the extension's build script.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=()
keep=
while [ $# -gt 0 ]; do
  case "$1" in
    --jobs) jobs=(--jobs "$2"); shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    *) echo "usage: scripts/build-cost.sh [--jobs N] [--keep DIR]" >&2; exit 2 ;;
  esac
done
[ -x /usr/bin/time ] || { echo "error: GNU time (/usr/bin/time) is needed: apt-get install time" >&2; exit 2; }
root="${keep:-$(mktemp -d)}"
mkdir -p "$root"
[ -n "$keep" ] || trap 'rm -rf "$root"' EXIT
cargo fetch --quiet
target="$root/target"

# Every 0.2 s: the sum of the resident memory (KiB) of every rustc alive, and the largest
# single rustc with its crate; keeps the largest of each in $1.sum and $1.one.
sample_rustc() {
  set +e +o pipefail
  local peak=0 one=0 sum line
  while :; do
    sum=0
    while read -r rss args; do
      sum=$((sum + rss))
      if [ "$rss" -gt "$one" ]; then
        one=$rss
        echo "$rss $(echo "$args" | sed -n 's/.*--crate-name \([^ ]*\).*/\1/p')" >"$1.one"
      fi
    done < <(ps -C rustc -o rss=,args= 2>/dev/null)
    if [ "$sum" -gt "$peak" ]; then
      peak=$sum
      echo "$peak" >"$1.sum"
    fi
    sleep 0.2
  done
}

gib() { echo "$1" | awk '{printf "%.1f GiB", $1 / 1048576}'; }

# The library's rlib, newest first (one file: features do not split the build).
rlib() { { ls -t "$target"/release/deps/libsuspgpu-*.rlib 2>/dev/null || true; } | head -1 | xargs -r stat -c '%n %Y'; }

# stage NAME CARGO_ARGS...: one timed cargo command and its table row.
stage() {
  local name="$1"
  shift
  local base="$root/$name"
  echo 0 >"$base.sum"
  echo "0 -" >"$base.one"
  sample_rustc "$base" &
  local sampler=$!
  local before start
  before="$(rlib)"
  start=$SECONDS
  if ! CARGO_TARGET_DIR="$target" /usr/bin/time -f '%M' -o "$base.time" cargo "$@" "${jobs[@]}" >"$base.log" 2>&1; then
    kill "$sampler" 2>/dev/null || true
    echo "error: stage $name failed; its log:" >&2
    tail -n 30 "$base.log" >&2
    exit 1
  fi
  local wall=$((SECONDS - start))
  kill "$sampler" 2>/dev/null || true
  wait "$sampler" 2>/dev/null || true
  local again=no
  [ "$(rlib)" = "$before" ] || again=yes
  read -r one crate <"$base.one"
  printf '| %s | %dm %02ds | %s | %s (%s) | %s | %s |\n' "$name" $((wall / 60)) $((wall % 60)) \
    "$(gib "$(tail -n 1 "$base.time")")" "$(gib "$one")" "$crate" "$(gib "$(cat "$base.sum")")" "$again"
}

echo "| stage | wall | largest process | largest rustc (crate) | all rustc at once | library compiled |"
echo "|---|---|---|---|---|---|"
stage release build --release
stage test-build test --release --no-run
stage python build --release -p suspgpu-python
touch src/sim/kernel.rs
stage kernel-rebuild build --release
