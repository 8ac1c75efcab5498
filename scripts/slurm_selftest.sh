#!/usr/bin/env bash
# Self-test of `reproduce-table1 --slurm` on a real one-node SLURM cluster on localhost.
#
# Installs Debian's slurm-wlm and munge when missing, starts munged (as user munge), slurmctld and slurmd
# (as root) with a minimal cgroup-free slurm.conf whose state, spool, socket and logs live in a temporary
# folder, then:
#   1. runs the `smoke` preset as one process (root A);
#   2. runs it again through sbatch/squeue (root B): a prepare job (demonstrations + training), a 3-task
#      job array (shards of the tuning sweep and of the test rows that do not depend on tuning) and the
#      merge + report job (merges each stage, selects, runs the tuned rows), with
#      `--slurm --shards 3 --wait`;
#   3. checks that tables.json, summaries.json and both stores' records are byte-identical to step 1's;
#   4. damages shard 1 (drops half its tuning records and leaves a torn line, deletes the merged stores
#      and the report), resubmits that one array task with `--tasks 1 --wait`, and checks again.
# Every daemon it started is stopped by pid on exit, and the temporary folder is removed. If anything
# cannot be installed or started it prints why and exits non-zero: it is never skipped silently.
#
# Environment: XTASK_BIN (the xtask binary to test; default: `cargo build --release -p xtask`),
# SLURM_SELFTEST_CPUS (--cpus-per-task of the jobs, default 1), SLURM_SELFTEST_KEEP=1 (keep the folder).
# Must run as root.
set -euo pipefail

say() { echo "slurm_selftest: $*" >&2; }
fail() {
    say "FAILED: $*"
    exit 1
}

repo=$(cd "$(dirname "$0")/.." && pwd)
export PATH="$PATH:/usr/sbin:/sbin"
[ "$(id -u)" = 0 ] || fail "must run as root (slurmctld and slurmd run as root, munged as user munge)"

# ---- 1. SLURM and munge ----
missing=()
for b in sbatch squeue scontrol sinfo scancel slurmctld slurmd munged setpriv; do
    command -v "$b" > /dev/null || missing+=("$b")
done
if [ ${#missing[@]} -gt 0 ]; then
    say "installing slurm-wlm and munge (missing: ${missing[*]})"
    command -v apt-get > /dev/null || fail "no apt-get to install slurm-wlm and munge (missing: ${missing[*]})"
    apt-get update -qq > /dev/null || fail "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge > /dev/null \
        || fail "apt-get install slurm-wlm munge failed"
    for b in "${missing[@]}"; do
        command -v "$b" > /dev/null || fail "$b still missing after installing slurm-wlm and munge"
    done
fi
id munge > /dev/null 2>&1 || fail "no user munge (the munge package creates it)"

# ---- 2. The binary under test ----
if [ -n "${XTASK_BIN:-}" ]; then
    bin=$(realpath "$XTASK_BIN")
else
    say "building xtask (cargo build --release -p xtask)"
    (cd "$repo" && cargo build --release -p xtask --quiet) || fail "cargo build --release -p xtask failed"
    bin="${CARGO_TARGET_DIR:-$repo/target}/release/xtask"
    bin=$(realpath "$bin")
fi
[ -x "$bin" ] || fail "no executable xtask at $bin"

# ---- 3. A one-node cluster in a temporary folder ----
tmp=$(mktemp -d /tmp/tvbid-slurm-selftest.XXXXXX)
chmod 755 "$tmp" # munged (user munge) must reach its socket folder
pids=()
cleanup() {
    local rc=$?
    if [ ${#pids[@]} -gt 0 ]; then
        scancel --partition=selftest > /dev/null 2>&1 || true
        for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
            kill "${pids[$i]}" 2> /dev/null || true
        done
        for p in "${pids[@]}"; do
            for _ in $(seq 50); do
                kill -0 "$p" 2> /dev/null || break
                sleep 0.1
            done
            kill -9 "$p" 2> /dev/null || true
        done
        say "stopped daemons ${pids[*]}"
    fi
    if [ "${SLURM_SELFTEST_KEEP:-0}" = 1 ]; then
        say "kept $tmp"
    else
        rm -rf "$tmp"
    fi
    exit $rc
}
trap cleanup EXIT
trap 'exit 130' INT TERM

port_free() { ! (exec 3<> "/dev/tcp/127.0.0.1/$1") 2> /dev/null; }
ctl_port=""
for _ in $(seq 50); do
    p=$((20000 + RANDOM % 20000))
    if port_free "$p" && port_free $((p + 1)); then
        ctl_port=$p
        break
    fi
done
[ -n "$ctl_port" ] || fail "found no two free TCP ports on 127.0.0.1"

mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log"
chown munge:munge "$tmp/munge"
chmod 755 "$tmp/munge"
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chown munge:munge "$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
setpriv --reuid=munge --regid=munge --init-groups -- munged --foreground \
    --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
    --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/munged.seed" \
    --log-file="$tmp/munge/munged.log" > "$tmp/log/munged.out" 2>&1 &
pids+=($!)

cpus=$(nproc)
cat > "$tmp/slurm.conf" << CONF
ClusterName=tvbidselftest
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$ctl_port
SlurmdPort=$((ctl_port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
ReturnToService=2
MailProg=/bin/true
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=selftest Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$tmp/slurm.conf"
unset SBATCH_PARTITION SBATCH_ACCOUNT SBATCH_QOS SLURM_JOB_ID SLURM_ARRAY_JOB_ID

logs_tail() {
    for f in "$tmp"/log/*; do
        echo "---- $f" >&2
        tail -n 15 "$f" >&2 || true
    done
}

for _ in $(seq 50); do
    [ -S "$tmp/munge/munge.socket" ] && break
    sleep 0.1
done
[ -S "$tmp/munge/munge.socket" ] || {
    logs_tail
    cat "$tmp/munge/munged.log" >&2 2> /dev/null || true
    fail "munged did not start"
}
slurmctld -D -f "$SLURM_CONF" > "$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N localhost > "$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=""
for _ in $(seq 60); do
    if [ "$(sinfo -h -n localhost -o %T 2> /dev/null)" = idle ]; then
        up=1
        break
    fi
    sleep 1
done
[ -n "$up" ] || {
    logs_tail
    fail "the one-node cluster did not come up (node state: $(sinfo -h -n localhost -o %T 2>&1 || true))"
}
say "cluster up: slurm $(sinfo --version | awk '{print $2}'), node localhost with $cpus CPUs, port $ctl_port, daemons ${pids[*]}"

# ---- 4. One process vs SLURM ----
one="$tmp/one"
multi="$tmp/slurm"
t0=$(date +%s.%N)
"$bin" reproduce-table1 --preset smoke --root "$one" > "$tmp/one.out" 2> "$tmp/one.err" \
    || {
        tail -n 20 "$tmp/one.err" >&2
        fail "the one-process run failed"
    }
t1=$(date +%s.%N)
timeout 1200 "$bin" reproduce-table1 --preset smoke --root "$multi" --slurm --shards 3 \
    --cpus-per-task "${SLURM_SELFTEST_CPUS:-1}" --time 30 --wait --poll-seconds 1 \
    || {
        logs_tail
        tail -n 30 "$multi"/results/*/slurm/logs/*.out >&2 || true
        fail "the SLURM run failed"
    }
t2=$(date +%s.%N)

res_one=$(echo "$one"/results/smoke-*)
res_multi=$(echo "$multi"/results/smoke-*)
[ "$(basename "$res_one")" = "$(basename "$res_multi")" ] || fail "different results folders: $res_one $res_multi"
compare() {
    local what=$1
    for f in tables.json summaries.json; do
        cmp "$res_one/$f" "$res_multi/$f" || fail "$what: $f differs from the one-process run's"
    done
    for st in tuning test; do
        cmp <(sort "$res_one/$st.jsonl") <(sort "$res_multi/$st.jsonl") \
            || fail "$what: the merged $st store's records differ from the one-process run's"
    done
    say "$what: tables.json, summaries.json and the $(cat "$res_multi"/tuning.jsonl "$res_multi"/test.jsonl | wc -l) store records are byte-identical to the one-process run's"
}
compare "3-task array + merge"

# ---- 5. Resume one failed task alone ----
shard1="$res_multi/tuning-shard1of3.jsonl"
total=$(wc -l < "$shard1")
keep=$((total / 2))
head -n "$keep" "$shard1" > "$tmp/shard1.part"
printf '{"torn' >> "$tmp/shard1.part"
mv "$tmp/shard1.part" "$shard1"
rm -f "$res_multi/tuning.jsonl" "$res_multi/test.jsonl" "$res_multi/tables.json" "$res_multi/summaries.json"
t3=$(date +%s.%N)
timeout 600 "$bin" reproduce-table1 --preset smoke --root "$multi" --slurm --shards 3 \
    --cpus-per-task "${SLURM_SELFTEST_CPUS:-1}" --time 30 --tasks 1 --wait --poll-seconds 1 \
    || {
        logs_tail
        tail -n 30 "$multi"/results/*/slurm/logs/*.out >&2 || true
        fail "resubmitting shard 1 failed"
    }
t4=$(date +%s.%N)
grep -q "torn last record" "$res_multi/slurm/logs/shard-1.out" || fail "shard 1 did not report the torn record it dropped"
grep -q "units ($keep done)" "$res_multi/slurm/logs/shard-1.out" || fail "shard 1 did not resume from its $keep stored records"
compare "shard 1 resumed alone ($keep of $total records kept)"

secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
say "wall time, smoke preset: one process $(secs "$t0" "$t1") s; SLURM prepare + 3-task array + merge $(secs "$t1" "$t2") s; resume of shard 1 + merge $(secs "$t3" "$t4") s (--cpus-per-task ${SLURM_SELFTEST_CPUS:-1}, $cpus CPUs)"
say "PASSED"
