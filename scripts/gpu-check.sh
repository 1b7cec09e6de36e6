#!/usr/bin/env bash
# The GPU check: builds in release, runs the GPU equivalence tests on the first hardware adapter,
# benchmarks W1 on it (rk4 and exact-w at 10^4, 10^5 and 10^6 trajectories) against this
# machine's CPU path, runs the default study on it, and prints one Markdown table.
#
#   scripts/gpu-check.sh            the first hardware adapter (an error if there is none)
#   scripts/gpu-check.sh --small    lavapipe at W1 x1 and x2 and a short study: about a minute
#                                   (scripts/test.sh runs this so that it cannot rot)
#
# Environment: GPU_CHECK_SMALL=1 is --small; SUSPGPU_ADAPTER=SUBSTRING picks the adapter;
# GPU_CHECK_SCALES="4 36 357" sets the W1 scales (2 800 trajectories each);
# GPU_CHECK_PREBUILT=1 builds nothing and runs target/release/suspgpu and the newest
# target/release/deps/suite-* (for a machine without the crate registry: build both elsewhere with
# `cargo build --release && cargo test --release --test suite --no-run` and bring them along; they
# need the machine's Vulkan loader and driver only). The full run takes a few minutes on an
# H100-class machine, most of it the CPU side of the 10^6 rk4 comparison. Needs bash, coreutils, sed and awk only. It fails if any step fails, W1's
# J1 or J2 differs from the CPU's by more than 1e-5 relative, or the study's J* by more than 1e-4.
set -euo pipefail
cd "$(dirname "$0")/.."

small="${GPU_CHECK_SMALL:-0}"
[ "${1:-}" = "--small" ] && small=1
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
  export XDG_RUNTIME_DIR
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

if [ "${GPU_CHECK_PREBUILT:-0}" = 1 ]; then
  tests="$(ls -t target/release/deps/suite-* | grep -v '\.d$' | head -1)"
else
  cargo build --release --quiet
  tests="$(cargo test --release --test suite --no-run 2>&1 | grep -o 'target/release/deps/suite-[0-9a-f]*' | head -1)"
fi
bin=target/release/suspgpu

# The adapter: the named one, lavapipe for --small, else the first hardware adapter.
if [ -n "${SUSPGPU_ADAPTER:-}" ]; then
  adapter="$SUSPGPU_ADAPTER"
elif [ "$small" = 1 ]; then
  adapter=llvmpipe
else
  # `adapters` lists best first, columns two spaces apart: number, name, type, ...
  adapter="$("$bin" adapters 2>/dev/null | awk -F '  +' 'NR > 1 && $3 != "Cpu" { print $2; exit }')"
  if [ -z "$adapter" ]; then
    "$bin" adapters >&2
    echo "gpu-check: no hardware adapter (--small runs on lavapipe)" >&2
    exit 1
  fi
fi
echo "gpu-check: adapter matching '$adapter'" >&2

# 1. The equivalence tests (GPU against the CPU in f32 and f64), on that adapter. Only tests
# that need no source files, so that a prebuilt test binary runs anywhere.
SUSPGPU_REQUIRE_GPU=1 SUSPGPU_TEST_ADAPTER="$adapter" "$tests" --nocapture --test-threads 1 \
  gpu::gpu_matches_cpu gpu::results_do_not_depend gpu::steps_per_dispatch_from \
  gpu::the_kahan_compensation gpu::batches_are_timed gpu::a_short_step_count >"$work/tests.log" 2>&1 || {
  cat "$work/tests.log" >&2
  echo "gpu-check: the GPU tests failed" >&2
  exit 1
}
passed="$(grep -o '[0-9]* passed' "$work/tests.log" | tail -1)"

# A number (or string) field of `bench --json`'s pretty output: the first with that name.
field() { sed -n -e "s/^ *\"$1\": \"\(.*\)\",\{0,1\}\$/\1/p" -e "s/^ *\"$1\": \([^\",]*\),\{0,1\}\$/\1/p" "$2" | head -1; }

# 2. W1 on the GPU with the CPU path beside it (bench --scale multiplies W1's 2 800 trajectories).
if [ "$small" = 1 ]; then scales="1 2"; repeat=1; else scales="4 36 357"; repeat=2; fi
scales="${GPU_CHECK_SCALES:-$scales}"
rows=()
for case in "rk4 1e-4" "exact-w 1e-3"; do
  set -- $case
  for scale in $scales; do
    j="$work/bench-$1-$scale.json"
    "$bin" bench --backend gpu --adapter "$adapter" --integrator "$1" --dt "$2" --scale "$scale" \
      --repeat "$repeat" --compare-cpu --json >"$j" 2>"$work/bench.err" || {
      cat "$work/bench.err" >&2
      exit 1
    }
    d="$(awk -v a="$(field max_rel_j1 "$j")" -v b="$(field max_rel_j2 "$j")" 'BEGIN { print (a > b ? a : b) }')"
    rows+=("$(field adapter "$j")|$1 dt $2|$(field trajectories "$j")|$(field traj_steps_per_s "$j")|$(field kernel_traj_steps_per_s "$j")|$(field kernel_timer "$j")|$(field gpu_kernel_s "$j")|$(field upload_s "$j")|$(field readback_s "$j")|$(field metrics_s "$j")|$(field speedup "$j")|$d")
    awk -v d="$d" 'BEGIN { exit !(d <= 1e-5) }' || {
      cat "$j" >&2
      echo "gpu-check: GPU and CPU disagree beyond 1e-5 (W1 $1 x$scale)" >&2
      exit 1
    }
  done
done

# 3. The default study (short in --small) on the GPU and on the CPU: the optima's J and k_s
# (results.csv: k_s in column 4, J in 7, the method last; "time" rows ran on the backend).
study=()
[ "$small" = 1 ] && study=(--model mr --speeds 10:20:10 --roads 2 --generations 10)
for b in gpu cpu; do
  t0="$(date +%s%N)"
  "$bin" run "${study[@]}" --backend "$b" --adapter "$adapter" -q -o "$work/study-$b" >"$work/study-$b.log" 2>&1 || {
    cat "$work/study-$b.log" >&2
    exit 1
  }
  declare "wall_$b=$(awk -v a="$t0" -v b="$(date +%s%N)" 'BEGIN { print (b - a) / 1e9 }')"
done
read -r dj dk < <(paste -d, "$work/study-gpu/results.csv" "$work/study-cpu/results.csv" | awk -F, '
  NR == 1 { n = NF / 2; next }
  $n == "time" { j = ($7 - $(n + 7)) / $(n + 7); k = ($4 - $(n + 4)) / $(n + 4)
                 j = j < 0 ? -j : j; k = k < 0 ? -k : k; if (j > dj) dj = j; if (k > dk) dk = k }
  END { print dj + 0, dk + 0 }')
# J* is what the study reports; k_s* may move within a flat optimum.
awk -v d="$dj" 'BEGIN { exit !(d <= 1e-4) }' || {
  echo "gpu-check: the study's J* differs between GPU and CPU by $dj (more than 1e-4)" >&2
  exit 1
}

# One table.
sci() { awk -v x="$1" 'BEGIN { if (x == "" || x == "null") print "-"; else printf "%.2e", x }'; }
ms() { awk -v x="$1" 'BEGIN { if (x == "" || x == "null") print "-"; else printf "%.1f", 1000 * x }'; }
echo
echo "| adapter | workload | trajectories | traj-steps/s end to end | kernel only | kernel ms (GPU timestamps) | upload ms | readback + metrics ms | CPU traj-steps/s | GPU / CPU | max rel diff J vs CPU f32 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for r in "${rows[@]}"; do
  IFS='|' read -r a w n e k timer g u rb mt x d <<<"$r"
  echo "| $a | W1 $w | $n | $(sci "$e") | $(sci "$k") ($timer) | $(ms "$g") | $(ms "$u") | $(ms "$(awk -v a="$rb" -v b="$mt" 'BEGIN { print a + b }')") | $(sci "$(awk -v e="$e" -v x="$x" 'BEGIN { print e / x }')") | $(awk -v x="$x" 'BEGIN { printf "%.2f", x }') | $(sci "$d") |"
done
kind="default"
[ "$small" = 1 ] && kind="short: ${study[*]}"
echo "| $a | study ($kind), $(awk -v g="$wall_gpu" -v c="$wall_cpu" 'BEGIN { printf "%.1f s, CPU %.1f s", g, c }') | - | - | - | - | - | - | - | $(awk -v g="$wall_gpu" -v c="$wall_cpu" 'BEGIN { printf "%.2f", c / g }') | J* $(sci "$dj"), k_s* $(sci "$dk") |"
worst="$(grep -E '^[A-Za-z]+ [a-z0-9-]+: worst' "$work/tests.log" | sed 's/: worst gpu vs f32/:/' | paste -sd ';' -)"
echo
echo "GPU tests on '$adapter': $passed; $worst"
