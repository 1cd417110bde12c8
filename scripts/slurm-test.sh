#!/usr/bin/env bash
# A real Slurm test: a one-node cluster on localhost (munged + slurmctld + slurmd as root, every
# file under a temporary directory, no systemd, no cgroups), then
#   1. the demo camera's white image as a 4-task array + afterok merge, compared byte for byte with
#      a local render;
#   2. `plenosim reproduce --quick --slurm` (a task per setup × image, then per setup, then the
#      report), whose REPORT.md results equal a local --quick run's, and whose rerun submits no
#      image task;
# a task that fails once is retried and named; a task that fails twice is named and cancels the
# jobs after it;
# and every daemon it started is stopped by PID on exit. Installs Debian's munge, slurmctld, slurmd
# and slurm-client if missing. Needs root (skipped otherwise). Usage: bash scripts/slurm-test.sh
# [PLENOSIM_BINARY] (default: target/debug/plenosim, built if missing, as scripts/test.sh leaves it).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
T0=$(date +%s.%N)
since() { awk -v now="$(date +%s.%N)" -v t="$1" 'BEGIN { printf "%.1f", now - t }'; }

if [ "$(id -u)" != 0 ]; then
    echo "slurm-test: skipped (a local cluster needs root)"
    exit 0
fi

# --- packages -----------------------------------------------------------------------------------
need=()
for p in munge slurmctld slurmd slurm-client; do
    dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 ||
        { apt-get update -qq >/dev/null && apt-get install -y -qq "${need[@]}" >/dev/null; }
fi
T_PKG=$(since "$T0")

BIN=${1:-$ROOT/target/debug/plenosim}
if [ ! -x "$BIN" ]; then
    cargo build --locked --quiet --bin plenosim
    BIN=$ROOT/target/debug/plenosim
fi
BIN=$(realpath "$BIN")

# --- the cluster --------------------------------------------------------------------------------
TMP=$(mktemp -d /tmp/plenosim-slurm.XXXXXX)
chmod 755 "$TMP" # munged refuses a world-writable socket directory
PIDS=()
cleanup() {
    local status=$?
    for pid in "${PIDS[@]}"; do
        kill "$pid" 2>/dev/null || true
    done
    for pid in "${PIDS[@]}"; do
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null || true
    done
    if [ "$status" -ne 0 ]; then
        echo "slurm-test: FAILED; logs:" >&2
        tail -n 20 "$TMP"/*.log "$TMP"/munge/*.log 2>/dev/null >&2 || true
        find "$TMP" -path '*slurm/logs/*' -exec tail -n 20 {} + >&2 2>/dev/null || true
    fi
    rm -rf "$TMP"
    exit "$status"
}
trap cleanup EXIT

mkdir -p "$TMP/munge" "$TMP/state" "$TMP/spool"
chmod 700 "$TMP/munge"
dd if=/dev/urandom of="$TMP/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$TMP/munge/munge.key"
SOCK=$TMP/munge/munge.socket
munged --foreground --force --key-file="$TMP/munge/munge.key" --socket="$SOCK" \
    --pid-file="$TMP/munge/munged.pid" --log-file="$TMP/munge/munged.log" \
    --seed-file="$TMP/munge/munged.seed" >"$TMP/munge/stderr.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 50); do [ -S "$SOCK" ] && break; sleep 0.1; done
[ -S "$SOCK" ] || { echo "munged did not start" >&2; exit 1; }

# The node as slurmd sees it; RealMemory at 90 % of free -m (above what slurmd detects drains it).
HW=$(slurmd -C | head -1 | tr ' ' '\n' | grep -E '^(CPUs|Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore)=' | tr '\n' ' ')
MEM=$(free -m | awk '/^Mem:/ { printf "%d", $2 * 0.9 }')
PORT=$((17000 + RANDOM % 2000))
export SLURM_CONF=$TMP/slurm.conf
cat >"$SLURM_CONF" <<EOF
ClusterName=plenosim-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/slurmctld.log
SlurmdLogFile=$TMP/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
MpiDefault=none
ReturnToService=2
MinJobAge=600
SlurmdTimeout=30
NodeName=localhost NodeAddr=127.0.0.1 $HW RealMemory=$MEM State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP OverSubscribe=NO
EOF
slurmctld -D -i -f "$SLURM_CONF" >"$TMP/slurmctld.stderr.log" 2>&1 &
PIDS+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" >"$TMP/slurmd.stderr.log" 2>&1 &
PIDS+=($!)
T1=$(date +%s.%N)
state=
for _ in $(seq 300); do
    state=$(sinfo -h -o %T 2>/dev/null || true)
    [ "$state" = idle ] && break
    sleep 0.1
done
[ "$state" = idle ] || { echo "the node is not idle: '$state'" >&2; exit 1; }
T_IDLE=$(since "$T1")

# --- 1. sharded render: 4-task array + afterok merge = a local render ---------------------------
W=$TMP/work
mkdir -p "$W/local" "$W/cluster"
"$BIN" camera design --lens "$ROOT/lenses/rodenstock-sironar-n-100mm-f5.6.toml" --focus-mm 500 \
    --f-number 5.6 --microlenses 129 -o "$W/camera.toml" >/dev/null
T2=$(date +%s.%N)
"$BIN" render --quiet --camera "$W/camera.toml" --white --spp 4 --seed 1 -o "$W/local/white.exr"
T_LOCAL=$(since "$T2")
# --dry-run writes the scripts and submits nothing.
"$BIN" slurm render --dry-run --shards 4 --camera "$W/camera.toml" --white --spp 4 --seed 1 \
    -o "$W/dry/white.exr" >/dev/null 2>&1 && { echo "--dry-run into a missing directory succeeded" >&2; exit 1; }
mkdir -p "$W/dry"
"$BIN" slurm render --dry-run --shards 4 --camera "$W/camera.toml" --white --spp 4 --seed 1 \
    -o "$W/dry/white.exr" >"$W/out.txt"
grep -q "dry run" "$W/out.txt"
grep -q -- "--array=1-4" "$W/dry/white.slurm/render.sbatch"
[ -z "$(squeue -h)" ] || { echo "--dry-run submitted: $(squeue -h)" >&2; exit 1; }
T2=$(date +%s.%N)
"$BIN" slurm render --shards 4 --cpus 1 --camera "$W/camera.toml" --white --spp 4 --seed 1 \
    -o "$W/cluster/white.exr"
T_CLUSTER=$(since "$T2")
cmp "$W/local/white.exr" "$W/cluster/white.exr"
cmp "$W/local/white.png" "$W/cluster/white.png"
# Rerun: everything is finished, nothing is submitted.
"$BIN" slurm render --shards 4 --cpus 1 --camera "$W/camera.toml" --white --spp 4 --seed 1 \
    -o "$W/cluster/white.exr" >"$W/out.txt"
grep -q "nothing to submit" "$W/out.txt"
# Rerun after losing a shard and the merged output: only that shard is submitted again.
rm "$W/cluster/white.shard-3-of-4.exr" "$W/cluster/white.exr"
"$BIN" slurm render --shards 4 --cpus 1 --camera "$W/camera.toml" --white --spp 4 --seed 1 \
    -o "$W/cluster/white.exr" >"$W/out.txt"
grep -q "1 to render (3 finished earlier, kept)" "$W/out.txt"
cmp "$W/local/white.exr" "$W/cluster/white.exr"
# A failing task is retried once, then named; the merge job is cancelled, not left pending.
cp "$W/camera.toml" "$W/flaky.toml"
if "$BIN" slurm render --shards 2 --cpus 1 --camera "$W/flaky.toml" --white --spp 1 \
    -o "$W/cluster/flaky.exr" --sbatch-arg=--export=ALL,PLENOSIM_MAX_SPP=0 >"$W/flaky.out" 2>&1; then
    echo "a render whose tasks all fail reported success" >&2
    exit 1
fi
grep -q "tasks failed twice: shard 1/2" "$W/flaky.out" || { cat "$W/flaky.out" >&2; exit 1; }
# ... and it really ran twice: both attempts are in the task's log, and it left failed/1.
for a in 1 2; do
    grep -q "task 1 attempt $a failed" "$W/cluster/flaky.slurm/logs/render-1.log" \
        || { cat "$W/cluster/flaky.slurm/logs/render-1.log" >&2; exit 1; }
done
[ -e "$W/cluster/flaky.slurm/failed/1" ] || { echo "no failed/1 marker" >&2; exit 1; }
# A task that fails on its first attempt and succeeds on the retry ends with the whole result,
# and the run names the retry: the tasks run a wrapper (--plenosim-bin) that fails task 1's first
# attempt (a marker file), then runs plenosim.
cat >"$W/fails-once.sh" <<EOF
#!/bin/bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 1 ] && [ ! -e "$W/failed-once" ]; then
    date >"$W/failed-once"
    echo "fails-once: the first attempt fails on purpose" >&2
    exit 3
fi
exec "$BIN" "\$@"
EOF
chmod +x "$W/fails-once.sh"
"$BIN" slurm render --shards 2 --cpus 1 --plenosim-bin "$W/fails-once.sh" --camera "$W/camera.toml" \
    --white --spp 4 --seed 1 -o "$W/cluster/once.exr" >"$W/once.out" 2>&1 || { cat "$W/once.out" >&2; exit 1; }
[ -e "$W/failed-once" ] || { echo "the wrapper was not run" >&2; exit 1; }
grep -q "retried   shard 1/2" "$W/once.out" || { cat "$W/once.out" >&2; exit 1; }
if grep -q "retried   shard 2/2" "$W/once.out"; then echo "shard 2 named as retried" >&2; exit 1; fi
grep -q "task 1 attempt 1 failed" "$W/cluster/once.slurm/logs/render-1.log"
cmp "$W/local/white.exr" "$W/cluster/once.exr"
[ -z "$(squeue -h)" ] || { echo "jobs left in the queue: $(squeue -h)" >&2; exit 1; }

# --- 2. reproduce --quick on the cluster = locally -----------------------------------------------
T3=$(date +%s.%N)
"$BIN" reproduce --quick --lenses "$ROOT/lenses" --out "$W/rq-local" >"$W/rq-local.out" 2>/dev/null
T_RQ_LOCAL=$(since "$T3")
T3=$(date +%s.%N)
"$BIN" reproduce --quick --slurm --cpus 1 --lenses "$ROOT/lenses" --out "$W/rq-cluster" | tee "$W/rq-cluster.out"
T_RQ_CLUSTER=$(since "$T3")
# One task per setup × image (2 setups × (white + 7 distances)), then per setup, then the report;
# the images are removed once their measurements are cached.
grep -q "16 image task(s) of 16" "$W/rq-cluster.out"
[ -z "$(find "$W/rq-cluster/cache" -name '*.f32')" ] || { echo "measurement images left in the cache" >&2; exit 1; }
# Rerun: everything is cached, no image task is submitted (--dry-run: scripts only).
"$BIN" reproduce --quick --slurm --dry-run --lenses "$ROOT/lenses" --out "$W/rq-cluster" >"$W/out.txt"
grep -q "0 image task(s) of 16" "$W/out.txt" || { cat "$W/out.txt" >&2; exit 1; }
# The results (Fig. 5 to Experiment V) must agree exactly; the later sections carry timings.
results() { sed '/^## Setups/,$d' "$1/REPORT.md"; }
diff <(results "$W/rq-local") <(results "$W/rq-cluster")
summary() { grep -E '^(Exp\.|Fig\. 6)' "$1"; }
diff <(summary "$W/rq-local.out") <(summary "$W/rq-cluster/slurm/logs/report.log")
[ "$(summary "$W/rq-local.out" | wc -l)" -ge 5 ]

echo "slurm-test: ok — packages ${T_PKG} s, node idle in ${T_IDLE} s; white 1161² px 4 spp: local ${T_LOCAL} s, 4-task array + merge ${T_CLUSTER} s, bytes identical; failing tasks retried and named; reproduce --quick: local ${T_RQ_LOCAL} s, Slurm ${T_RQ_CLUSTER} s (16 image + 2 setup tasks + report), REPORT results identical; total $(since "$T0") s"
