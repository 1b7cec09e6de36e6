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
# GPU_CHECK_PREBUILT=1 builds nothing and runs target/release/suspgpu and the newest
# target/release/deps/gpu-* (for a machine without the crate registry: build them elsewhere and
# bring them along). The script fails if any step fails or any result disagrees with the CPU.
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
  tests="$(ls -t target/release/deps/gpu-* | grep -v '\.d$' | head -1)"
else
  cargo build --release --quiet
  tests="$(cargo test --release --test gpu --no-run 2>&1 | grep -o 'target/release/deps/gpu-[0-9a-f]*' | head -1)"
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
  gpu_matches_cpu results_do_not_depend steps_per_dispatch_from the_kahan_compensation \
  batches_are_timed a_short_step_count >"$work/tests.log" 2>&1 || {
  cat "$work/tests.log" >&2
  echo "gpu-check: the GPU tests failed" >&2
  exit 1
}
passed="$(grep -o '[0-9]* passed' "$work/tests.log" | tail -1)"

# 2. W1 on the GPU with the CPU path beside it (bench --scale multiplies W1's 2 800 trajectories).
if [ "$small" = 1 ]; then scales="1 2"; repeat=1; else scales="4 36 357"; repeat=2; fi
rows=()
for case in "rk4 1e-4" "exact-w 1e-3"; do
  set -- $case
  for scale in $scales; do
    "$bin" bench --backend gpu --adapter "$adapter" --integrator "$1" --dt "$2" --scale "$scale" \
      --repeat "$repeat" --compare-cpu --json >"$work/bench.json" 2>"$work/bench.err" || {
      cat "$work/bench.err" >&2
      exit 1
    }
    rows+=("$(jq -r '[
        .adapter, "\(.integrator) dt \(.dt)", .trajectories, .traj_steps_per_s, .kernel_traj_steps_per_s, .kernel_timer,
        .phases.gpu_kernel_s, .phases.upload_s, .phases.readback_s + .phases.metrics_s,
        .cpu.traj_steps_per_s, .cpu.speedup, ([.cpu.max_rel_j1, .cpu.max_rel_j2] | max)
      ] | @tsv' "$work/bench.json")")
    jq -e '.cpu.max_rel_j1 <= 1e-5 and .cpu.max_rel_j2 <= 1e-5' "$work/bench.json" >/dev/null || {
      echo "gpu-check: GPU and CPU disagree beyond 1e-5: $(cat "$work/bench.json")" >&2
      exit 1
    }
  done
done

# 3. The default study (short in --small) on the GPU and on the CPU: the optima's J and k_s.
study=()
[ "$small" = 1 ] && study=(--model mr --speeds 10:20:10 --roads 2 --generations 10)
for b in gpu cpu; do
  "$bin" run "${study[@]}" --backend "$b" --adapter "$adapter" -q -o "$work/study-$b" >"$work/study-$b.log" 2>&1 || {
    cat "$work/study-$b.log" >&2
    exit 1
  }
done
study_row="$(jq -rn --slurpfile g "$work/study-gpu/results.json" --slurpfile c "$work/study-cpu/results.json" '
  def rel(a; b): if a == b then 0 else ((a - b) / b | fabs) end;
  [ range($g[0].runs | length) as $r | $g[0].runs[$r] | select(.method == "time") | range(.speeds | length) as $s
    | [$g[0].runs[$r].speeds[$s], $c[0].runs[$r].speeds[$s]]
    | [rel(.[0].opt.J; .[1].opt.J), rel(.[0].optimum.ks; .[1].optimum.ks)] ] as $d
  | [$g[0].adapter, $g[0].wall_s, $c[0].wall_s, ($d | map(.[0]) | max), ($d | map(.[1]) | max)] | @tsv')"

# J* is what the study reports; k_s* may move within a flat optimum.
awk -v d="$(cut -f4 <<<"$study_row")" 'BEGIN { exit !(d <= 1e-4) }' || {
  echo "gpu-check: the study's J* differs between GPU and CPU by more than 1e-4: $study_row" >&2
  exit 1
}

# One table.
sci() { awk -v x="$1" 'BEGIN { if (x == "" || x == "null") print "-"; else printf "%.2e", x }'; }
ms() { awk -v x="$1" 'BEGIN { if (x == "" || x == "null") print "-"; else printf "%.1f", 1000 * x }'; }
echo
echo "| adapter | workload | trajectories | traj-steps/s end to end | kernel only | kernel ms (GPU timestamps) | upload ms | readback + metrics ms | CPU traj-steps/s | GPU / CPU | max rel diff J vs CPU f32 |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
for r in "${rows[@]}"; do
  IFS=$'\t' read -r a w n e k timer g u rm c x d <<<"$r"
  echo "| $a | W1 $w | $n | $(sci "$e") | $(sci "$k") ($timer) | $(ms "$g") | $(ms "$u") | $(ms "$rm") | $(sci "$c") | $(awk -v x="$x" 'BEGIN { printf "%.2f", x }') | $(sci "$d") |"
done
IFS=$'\t' read -r a gs cs dj dk <<<"$study_row"
kind="default"
[ "$small" = 1 ] && kind="short: ${study[*]}"
echo "| $a | study ($kind), wall $(awk -v g="$gs" -v c="$cs" 'BEGIN { printf "%.1f s, CPU %.1f s", g, c }') | - | - | - | - | - | - | - | $(awk -v g="$gs" -v c="$cs" 'BEGIN { printf "%.2f", c / g }') | J* $(sci "$dj"), k_s* $(sci "$dk") |"
worst="$(grep -E '^[A-Za-z]+ [a-z0-9-]+: worst' "$work/tests.log" | sed 's/: worst gpu vs f32/:/' | paste -sd ';' -)"
echo
echo "GPU tests on '$adapter': $passed; $worst"
