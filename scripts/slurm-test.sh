#!/usr/bin/env bash
# Runs a small sharded study through a REAL one-node Slurm on this machine and checks that the
# merged shards are the unsharded study: results.csv byte for byte, results.json's runs equal
# apart from wall_s.
#
#     scripts/slurm-test.sh [SUSPGPU_BIN]      # default: $SUSPGPU_BIN or target/release/suspgpu
#
# Installs Debian's slurmctld, slurmd, slurm-client and munge when missing (as root), writes a
# private configuration (its own folder, ports and state; /etc/slurm is not touched), starts
# munged (unless one already answers), slurmctld and slurmd, submits examples/slurm/study.sbatch
# (the array and the dependent merge) with sbatch and waits at most SUSPGPU_SLURM_TIMEOUT seconds
# (180). Every daemon it started is stopped by its PID file on every exit path.
#
# When Slurm cannot be installed or started it prints SKIP and exits 0, unless CI=true or
# SUSPGPU_REQUIRE_SLURM=1, where that is a failure (exit 1).
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"

bin="${1:-${SUSPGPU_BIN:-target/release/suspgpu}}"
timeout_s="${SUSPGPU_SLURM_TIMEOUT:-180}"
shards=3
study="--speeds 10:30 --roads 3 --length 30 --population 8 --generations 4 --bootstrap 30 --backend cpu -q"
# Ports of our own, so that a Slurm already configured on this machine is left alone.
ctld_port=16817
slurmd_port=16818

work=""
started_pids=() # PID files of the daemons this script started, in start order
job_ids=()      # jobs submitted, cancelled on the way out if still there
t0=$EPOCHREALTIME
t_install=0 t_start=0 t_jobs=0

log() { echo "slurm-test: $*" >&2; }

# Seconds since START (an $EPOCHREALTIME), to a tenth.
since() { awk -v a="$1" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f", b - a }'; }

pass() {
  echo "slurm-test: PASS: $shards Slurm array shards merged = the unsharded study" \
    "(install ${t_install} s, start ${t_start} s, array+merge ${t_jobs} s, total $(since "$t0") s)"
  exit 0
}

fail() {
  echo "slurm-test: FAIL: $*"
  exit 1
}

# Slurm missing or not starting: a failure where Slurm is required, else a loud skip.
unavailable() {
  if [ "${CI:-}" = true ] || [ "${SUSPGPU_REQUIRE_SLURM:-}" = 1 ]; then
    fail "Slurm unavailable (required by CI=true or SUSPGPU_REQUIRE_SLURM=1): $*"
  fi
  echo "slurm-test: SKIP: Slurm unavailable: $* (set SUSPGPU_REQUIRE_SLURM=1 to make this a failure)"
  exit 0
}

# Logs that explain a failure.
show_logs() {
  [ -n "$work" ] && [ -d "$work" ] || return 0
  local f
  for f in "$work"/log/*.log "$work"/jobs/slurm-*.out; do
    [ -s "$f" ] || continue
    echo "----- $f (last 20 lines)" >&2
    tail -n 20 "$f" >&2
  done
}

# Stop a daemon by its PID file: TERM, up to 10 s, then KILL; never by name.
stop_daemon() {
  local pidfile="$1" pid i
  [ -s "$pidfile" ] || return 0
  pid="$(cat "$pidfile")"
  kill -TERM "$pid" 2>/dev/null || return 0
  for i in $(seq 50); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.2
  done
  log "pid $pid ($pidfile) ignored TERM; killing it"
  kill -KILL "$pid" 2>/dev/null || true
}

# A job still queued or running when we stop (timeout, failure, interrupt): slurmstepd outlives
# slurmd, so cancel the jobs first and give their processes a few seconds to end.
cancel_jobs() {
  [ ${#job_ids[@]} -gt 0 ] && [ -n "${SLURM_CONF:-}" ] || return 0
  scancel "${job_ids[@]}" 2>/dev/null || true
  wait_for "cancelled jobs" 10 no_jobs_left || true
}

no_jobs_left() { [ -z "$(squeue -h -o %i 2>/dev/null)" ]; }

cleanup() {
  local rc=$? i
  trap - EXIT INT TERM
  [ "$rc" = 0 ] || show_logs
  cancel_jobs
  # Reverse start order: slurmd, slurmctld, then munged, which the others need to shut down.
  for ((i = ${#started_pids[@]} - 1; i >= 0; i--)); do stop_daemon "${started_pids[i]}"; done
  if [ -n "$work" ] && [ -d "$work" ]; then
    if [ "${SUSPGPU_KEEP:-}" = 1 ]; then log "kept $work"; else rm -rf "$work"; fi
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

have_slurm() {
  command -v sbatch >/dev/null && command -v scontrol >/dev/null &&
    command -v slurmctld >/dev/null && command -v slurmd >/dev/null &&
    command -v munged >/dev/null && command -v munge >/dev/null
}

# Debian's packages, when missing and this shell may install them.
install_slurm() {
  local t=$EPOCHREALTIME
  if ! have_slurm; then
    [ "$(id -u)" = 0 ] || unavailable "not installed, and installing needs root"
    command -v apt-get >/dev/null || unavailable "not installed, and no apt-get"
    log "installing slurmctld slurmd slurm-client munge"
    { apt-get update -qq &&
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        slurmctld slurmd slurm-client munge >/dev/null; } || unavailable "apt-get install failed"
    have_slurm || unavailable "installed, but commands are missing"
  fi
  t_install="$(since "$t")"
}

# munge authenticates every Slurm message. Reuse a munged that already answers; otherwise start
# one as the munge user (it refuses root) on its standard socket, which Slurm uses.
start_munge() {
  if munge -n 2>/dev/null | unmunge >/dev/null 2>&1; then
    log "using the munged already running"
    return 0
  fi
  id munge >/dev/null 2>&1 || unavailable "no munge user"
  if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    if command -v mungekey >/dev/null; then
      mungekey --create --keyfile=/etc/munge/munge.key
    else
      dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=1024 status=none
    fi
    chown munge: /etc/munge/munge.key
    chmod 0400 /etc/munge/munge.key
  fi
  # /run/munge is a tmpfs folder that only systemd would create.
  mkdir -p /run/munge /var/lib/munge /var/log/munge
  chown munge: /run/munge /var/lib/munge /var/log/munge
  chmod 0755 /run/munge
  local pidfile=/run/munge/munged.pid
  rm -f "$pidfile"
  runuser -u munge -- munged --pid-file="$pidfile" ||
    unavailable "munged did not start (see /var/log/munge/munged.log)"
  started_pids+=("$pidfile")
  wait_for "munged" 10 sh -c 'munge -n | unmunge >/dev/null 2>&1' ||
    unavailable "munged does not answer"
}

# Retry a command until it succeeds or LIMIT seconds pass.
wait_for() {
  local what="$1" limit="$2" end=$((SECONDS + $2))
  shift 2
  until "$@" >/dev/null 2>&1; do
    [ $SECONDS -lt $end ] || { log "$what not ready after ${limit}s"; return 1; }
    sleep 0.2
  done
}

# A one-node cluster on 127.0.0.1 in $work. This sandbox has no cgroup controllers, so process
# tracking is by process group and the task, accounting and job-gathering plugins are off; jobs
# run as root here, which Slurm allows by default (DisableRootJobs=NO).
write_config() {
  local host node
  host="$(hostname -s)"
  # The node's real CPUs, sockets and memory, as slurmd sees them.
  node="$(slurmd -C | head -n 1)"
  [[ "$node" == NodeName=* ]] || unavailable "slurmd -C gave no node line: $node"
  mkdir -p "$work"/{state,spool,log,run,jobs}
  cat >"$work/slurm.conf" <<EOF
ClusterName=suspgpu-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SchedulerType=sched/backfill
# Start jobs as soon as they are submitted rather than at the next scheduling pass.
SchedulerParameters=batch_sched_delay=0
# Keep finished jobs visible to scontrol (there is no accounting database to ask).
MinJobAge=600
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
  # Every Slurm command and daemon, and the jobs, read this instead of /etc/slurm/slurm.conf.
  export SLURM_CONF="$work/slurm.conf"
}

port_free() { ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

start_slurm() {
  local t=$EPOCHREALTIME p
  for p in $ctld_port $slurmd_port; do
    port_free "$p" || unavailable "port $p on 127.0.0.1 is in use"
  done
  start_munge
  write_config
  # -i: ignore state from an earlier run; both daemonise and write their PID files.
  slurmctld -i -f "$SLURM_CONF" || unavailable "slurmctld did not start"
  started_pids+=("$work/run/slurmctld.pid")
  wait_for "slurmctld" 20 scontrol ping || unavailable "slurmctld does not answer"
  slurmd -f "$SLURM_CONF" || unavailable "slurmd did not start"
  started_pids+=("$work/run/slurmd.pid")
  wait_for "the node" 30 node_idle || unavailable "the node never became idle"
  t_start="$(since "$t")"
}

node_idle() { sinfo -h -o %T | grep -qx idle; }

# A job's state (PENDING, RUNNING, COMPLETED, FAILED, ...), from scontrol: with no accounting
# there is no sacct. An array job gives one line per task (or per pending range).
job_states() { scontrol -o show job "$1" | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }

# Wait for the merge job; fail fast once it, or a shard, cannot succeed.
wait_jobs() {
  local array_id="$1" merge_id="$2" end=$((SECONDS + timeout_s)) state
  while :; do
    state="$(job_states "$merge_id" || true)"
    case "$state" in
      COMPLETED) return 0 ;;
      FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE | PREEMPTED)
        log "array job: $(job_states "$array_id" | sort | uniq -c | xargs)"
        fail "merge job $merge_id ended $state" ;;
    esac
    [ $SECONDS -lt $end ] || {
      log "array job: $(job_states "$array_id" | sort | uniq -c | xargs); merge job: $state"
      scontrol show job "$merge_id" >&2 || true
      fail "jobs not done after ${timeout_s}s"
    }
    sleep 0.5
  done
}

# Submit through the example itself, so the example is what is tested.
run_jobs() {
  local t=$EPOCHREALTIME ids array_id merge_id
  ids="$(cd "$work/jobs" && SUSPGPU_BIN="$bin" SUSPGPU_ARGS="$study" SUSPGPU_SHARDS=$shards \
    bash "$repo/examples/slurm/study.sbatch")" || fail "sbatch refused the jobs"
  [[ "$ids" =~ ^ARRAY_JOB_ID=([0-9]+)\ MERGE_JOB_ID=([0-9]+)$ ]] || fail "unexpected submit output: $ids"
  array_id="${BASH_REMATCH[1]}" merge_id="${BASH_REMATCH[2]}"
  job_ids=("$array_id" "$merge_id")
  log "array job $array_id ($shards tasks), merge job $merge_id"
  # The unsharded study, on this shell, while Slurm runs the shards.
  # shellcheck disable=SC2086 # $study is a list of flags
  "$bin" run $study -o "$work/whole" >"$work/log/whole.log" 2>&1 || fail "the unsharded run failed"
  wait_jobs "$array_id" "$merge_id"
  t_jobs="$(since "$t")"
}

compare() {
  local merged="$work/jobs/results/merged" k
  for ((k = 0; k < shards; k++)); do
    [ -s "$work/jobs/results/shard-$k/results.json" ] || fail "shard $k wrote no results.json"
  done
  [ -s "$merged/results.json" ] || fail "the merge wrote no results.json"
  cmp "$merged/results.csv" "$work/whole/results.csv" || fail "results.csv differs from the unsharded run"
  python3 - "$merged/results.json" "$work/whole/results.json" <<'EOF' || fail "results.json runs differ from the unsharded run"
import json, sys
def runs(path):
    with open(path) as f:
        runs = json.load(f)["runs"]
    for r in runs:
        r.pop("wall_s", None)
    return runs
a, b = runs(sys.argv[1]), runs(sys.argv[2])
if not a or a != b:
    print(f"merged: {len(a)} runs, unsharded: {len(b)} runs, equal: {a == b}", file=sys.stderr)
    sys.exit(1)
EOF
}

main() {
  [ -x "$bin" ] || fail "no suspgpu binary at $bin (build it: cargo build --release)"
  bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
  command -v python3 >/dev/null || fail "python3 is needed to compare results.json"
  install_slurm
  [ "$(id -u)" = 0 ] || unavailable "starting munged and slurmd needs root"
  work="$(mktemp -d /tmp/suspgpu-slurm.XXXXXX)"
  chmod 0755 "$work"
  start_slurm
  run_jobs
  compare
  pass
}

main
