#!/usr/bin/env bash
# The Slurm array workflow against a real Slurm: starts munged, slurmctld and
# slurmd on this machine (a private state directory, free ports, a generated
# slurm.conf; no cgroups), submits examples/slurm_preprocess.sbatch as an
# array over synthetic plants, checks that every shape is written once and
# none twice, cancels one task mid-shape (scancel: SIGTERM), resubmits only
# that index and checks the resume; then a few small jobs check the script's
# binary lookup, its usage line and the shard mapping of resubmitted subsets.
# Prints a table of the run (docs/slurm.md holds a measured one).
#
#   tests/slurm/test_slurm.sh CLOUDSDF_BINARY REPO_ROOT WORK_DIR
#
# Needs root (as CI runs) and slurm-wlm + munge; exits 77 (ctest: skipped)
# where they are absent, unless CLOUDSDF_REQUIRE_SLURM=1 (CI), then fails.
# Every daemon it starts is stopped on exit.
set -euo pipefail

BIN=$(readlink -f "${1:?usage: test_slurm.sh CLOUDSDF_BINARY REPO_ROOT WORK_DIR}")
REPO=$(readlink -f "${2:?repo root}")
WORK=${3:?work dir}
SCRIPT=$REPO/examples/slurm_preprocess.sbatch
SHAPES=${SLURM_TEST_SHAPES:-8}
TASKS=4
CANCEL=1  # the array task cancelled mid-run
SETTINGS="--resolution 128 --count 100000 --surface-count 5000"

skip() {
    echo "SKIP: $*"
    if [ "${CLOUDSDF_REQUIRE_SLURM:-0}" = 1 ]; then echo "FAIL: CLOUDSDF_REQUIRE_SLURM=1"; exit 1; fi
    exit 77
}
fail() { echo "FAIL: $*"; exit 1; }
for p in munged munge slurmctld slurmd sbatch squeue scontrol scancel python3; do
    command -v "$p" >/dev/null 2>&1 || skip "$p is not installed (Debian: apt-get install slurm-wlm munge)"
done
[ "$(id -u)" -eq 0 ] || skip "needs root (slurmd runs the jobs as their users)"
[ -x "$BIN" ] || fail "no binary at $BIN"

rm -rf "$WORK"
mkdir -p "$WORK"
WORK=$(readlink -f "$WORK")
chmod 755 "$WORK"
# munged wants its socket's directory and every parent searchable by all, and
# a short socket path: else its files go to a private directory under /tmp
MUNGE=$WORK
reachable() {
    local d=$1
    while [ "$d" != / ]; do
        [ -n "$(find "$d" -maxdepth 0 -perm -o+x)" ] || return 1
        d=$(dirname "$d")
    done
}
if [ ${#WORK} -gt 80 ] || ! reachable "$WORK"; then
    MUNGE=$(mktemp -d /tmp/cloudsdf-munge.XXXXXX)
    chmod 755 "$MUNGE"
fi
mkdir -p "$WORK"/{state,spool,log,logs,src/plants}

free_ports() {  # two free TCP ports on localhost
    python3 - <<'EOF'
import socket
ss = [socket.socket() for _ in range(2)]
for s in ss: s.bind(("127.0.0.1", 0))
print(" ".join(str(s.getsockname()[1]) for s in ss))
EOF
}
read -r CTLD_PORT SLURMD_PORT < <(free_ports)
NODE=$(hostname -s)
CPUS=$(nproc)
MEM_MB=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512 ))

cleanup() {
    set +e
    if [ -f "$WORK/slurmctld.pid" ]; then
        SLURM_CONF=$WORK/slurm.conf scancel --quiet --user=root 2>/dev/null
        for _ in $(seq 50); do
            [ -z "$(SLURM_CONF=$WORK/slurm.conf squeue -h 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
    for pidfile in "$WORK/slurmd.pid" "$WORK/slurmctld.pid" "$MUNGE/munged.pid"; do
        [ -f "$pidfile" ] || continue
        pid=$(cat "$pidfile")
        kill "$pid" 2>/dev/null
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -9 "$pid" 2>/dev/null
        rm -f "$pidfile"
    done
    [ "$MUNGE" != "$WORK" ] && rm -rf "$MUNGE"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

# --- the cluster: one node, this machine -------------------------------------------
dd if=/dev/urandom of="$MUNGE/munge.key" bs=1024 count=1 status=none
chmod 600 "$MUNGE/munge.key"
munged --key-file="$MUNGE/munge.key" --socket="$MUNGE/munge.sock" --pid-file="$MUNGE/munged.pid" \
       --log-file="$MUNGE/munged.log" --seed-file="$MUNGE/munged.seed" ||
    { cat "$MUNGE/munged.log"; fail "munged did not start"; }
cat > "$WORK/slurm.conf" <<EOF
ClusterName=cloudsdftest
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE/munge.sock
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
KillWait=30
MinJobAge=600
NodeName=$NODE NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=test Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$WORK/slurm.conf
slurmctld -f "$SLURM_CONF" || fail "slurmctld did not start: $(tail -5 "$WORK/log/slurmctld.log")"
slurmd -f "$SLURM_CONF" || fail "slurmd did not start: $(tail -5 "$WORK/log/slurmd.log")"
for _ in $(seq 150); do
    [ "$(sinfo -h -n "$NODE" -o %t 2>/dev/null)" = idle ] && break
    sleep 0.2
done
[ "$(sinfo -h -n "$NODE" -o %t)" = idle ] ||
    fail "node not idle: $(sinfo 2>&1); $(tail -5 "$WORK/log/slurmctld.log")"
echo "slurm $(slurmd -V | cut -d' ' -f2): $NODE, $CPUS CPUs, ports $CTLD_PORT/$SLURMD_PORT"

# --- the data: synthetic corn plants, a DeepSDF split ------------------------------
names=()
for k in $(seq 0 $((SHAPES - 1))); do
    name=$(printf 'p%02d' "$k")
    "$BIN" synth plant --seed $((k + 1)) -o "$WORK/src/plants/$name.ply" >/dev/null
    names+=("\"$name\"")
done
echo "{\"corn\": {\"plants\": [$(IFS=,; echo "${names[*]}")]}}" > "$WORK/split.json"
DATA=$WORK/data
mapfile -t SORTED < <("$BIN" preprocess --list --source "$WORK/src" --split "$WORK/split.json" \
                      --data-dir "$DATA" | cut -f1)
[ "${#SORTED[@]}" -eq "$SHAPES" ] || fail "split lists ${#SORTED[@]} shapes"

files_of() {  # the three outputs of dataset/class/instance
    local c=${1#*/}
    echo "$DATA/SdfSamples/corn/$c.npz $DATA/NormalizationParameters/corn/$c.npz $DATA/SurfaceSamples/corn/$c.ply"
}
complete() {  # 0 when all three exist
    local f
    for f in $(files_of "$1"); do [ -f "$f" ] || return 1; done
}
temporaries() { find "$WORK" -path "$WORK/spool" -prune -o -name '.*cloudsdf-tmp*' -print; }
wait_job() {  # until no task of job $1 is queued or running
    local deadline=$((SECONDS + ${2:-240}))
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do
        [ $SECONDS -lt $deadline ] || fail "job $1 still running after ${2:-240} s: $(squeue)"
        sleep 0.5
    done
}
state_of() { scontrol show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }
log_of() { cat "$WORK/logs/$1.log" 2>/dev/null; }
now() { date +%s.%N; }

# --- 1. the array, one task cancelled mid-shape ---------------------------------------
# -c 1: two tasks at once on a 2-CPU machine, writing the same data directory
t0=$(now)
JOB=$(CLOUDSDF=$BIN CLOUDSDF_ARGS=$SETTINGS sbatch --parsable --array=0-$((TASKS - 1)) -c 1 \
      --chdir "$WORK" -o "$WORK/logs/%A_%a.log" "$SCRIPT" "$WORK/src" "$WORK/split.json" "$DATA")
JOB=${JOB%%;*}
first=${SORTED[$CANCEL]}  # task CANCEL's shapes: CANCEL, CANCEL + TASKS, ...
deadline=$((SECONDS + 240))
until complete "$first"; do
    [ $SECONDS -lt $deadline ] || fail "task $CANCEL wrote nothing in 240 s: $(log_of "${JOB}_$CANCEL")"
    sleep 0.1
done
[ "$(state_of "${JOB}_$CANCEL")" = RUNNING ] || fail "task $CANCEL is not running any more"
scancel "${JOB}_$CANCEL"
t_cancel=$(now)
wait_job "$JOB"
t1=$(now)
echo "--- log of the cancelled task"; log_of "${JOB}_$CANCEL"
[ "$(state_of "${JOB}_$CANCEL")" = CANCELLED ] || fail "task $CANCEL: $(state_of "${JOB}_$CANCEL")"
log_of "${JOB}_$CANCEL" | grep -q "^error: interrupted by SIGTERM$" ||
    fail "task $CANCEL did not stop on SIGTERM"
[ -z "$(temporaries)" ] || fail "temporaries left after scancel: $(temporaries)"
missing=()
for k in $(seq 0 $((SHAPES - 1))); do
    complete "${SORTED[$k]}" || missing+=("$k")
done
[ "${#missing[@]}" -ge 1 ] || fail "the cancelled task had finished everything (too fast to cancel)"
for k in "${missing[@]}"; do
    [ $((k % TASKS)) -eq $CANCEL ] || fail "shape $k of another task is missing"
done
done_first=0 per_shape=()
for t in $(seq 0 $((TASKS - 1))); do
    [ "$t" -eq $CANCEL ] && continue
    [ "$(state_of "${JOB}_$t")" = COMPLETED ] || fail "task $t: $(state_of "${JOB}_$t"): $(log_of "${JOB}_$t")"
    summary=$(log_of "${JOB}_$t" | grep " shapes in the split")
    d=$(sed -n 's/.*: \([0-9]*\) done, \([0-9]*\) skipped, 0 failed.*/\1/p' <<<"$summary")
    [ -n "$d" ] || fail "task $t summary: $summary"
    expected=$(( (SHAPES - t + TASKS - 1) / TASKS ))
    [ "$d" -eq "$expected" ] || fail "task $t converted $d shapes, not its $expected"
    done_first=$((done_first + d))
    per_shape+=("$(sed -n 's/.*; \([0-9.]*\) s per converted shape.*/\1/p' <<<"$summary")")
done
# every shape complete so far was written once: remember its files
find "$DATA" -type f -printf '%i %T@ %p\n' | sort -k3 > "$WORK/before.txt"

# --- 2. resubmit only the cancelled index ------------------------------------------
t2=$(now)
JOB2=$(CLOUDSDF=$BIN CLOUDSDF_ARGS=$SETTINGS CLOUDSDF_SHARDS=$TASKS sbatch --parsable \
       --array=$CANCEL -c 1 --chdir "$WORK" -o "$WORK/logs/%A_%a.log" \
       "$SCRIPT" "$WORK/src" "$WORK/split.json" "$DATA")
JOB2=${JOB2%%;*}
wait_job "$JOB2"
t3=$(now)
echo "--- log of the resubmitted task"; log_of "${JOB2}_$CANCEL"
[ "$(state_of "${JOB2}_$CANCEL")" = COMPLETED ] || fail "resubmitted task: $(state_of "${JOB2}_$CANCEL")"
resumed=$(log_of "${JOB2}_$CANCEL" | grep " shapes in the split")
own=$(( (SHAPES - CANCEL + TASKS - 1) / TASKS ))
grep -q "in this shard ($CANCEL/$TASKS): ${#missing[@]} done, $((own - ${#missing[@]})) skipped, 0 failed" \
    <<<"$resumed" || fail "resume: $resumed"
for k in $(seq 0 $((SHAPES - 1))); do complete "${SORTED[$k]}" || fail "shape $k missing after the resume"; done
[ -z "$(temporaries)" ] || fail "temporaries left: $(temporaries)"
# none written twice: every file that existed is the same file, untouched
while read -r inode mtime path; do
    [ "$(find "$path" -printf '%i %T@')" = "$inode $mtime" ] || fail "$path was rewritten"
done < "$WORK/before.txt"
[ $((done_first + own)) -eq "$SHAPES" ] ||
    fail "converted $done_first + $own shapes for $SHAPES"
[ "$(find "$DATA/SdfSamples" -name '*.npz' | wc -l)" -eq "$SHAPES" ] || fail "not $SHAPES sample files"

# --- 3. small jobs: the script's lookup, its usage line, subsets of indices ---------
# the binary next to the script when CLOUDSDF is unset and PATH has none
if [ "$BIN" = "$REPO/build/cloudsdf" ]; then
    J=$(env -u CLOUDSDF PATH=/usr/sbin:/usr/bin:/sbin:/bin CLOUDSDF_ARGS=--list sbatch --parsable \
        --array=0 -c 1 --chdir "$WORK" -o "$WORK/logs/%A_%a.log" \
        "$SCRIPT" "$WORK/src" "$WORK/split.json" "$DATA")
    J=${J%%;*}; wait_job "$J"
    log_of "${J}_0" | grep -q "$REPO/examples/../build/cloudsdf" ||
        fail "binary not found beside the script: $(log_of "${J}_0")"
    [ "$(state_of "${J}_0")" = COMPLETED ] || fail "lookup job: $(log_of "${J}_0")"
fi
# a missing argument: an error and the usage line, nonzero
J=$(CLOUDSDF=$BIN sbatch --parsable --array=0 -c 1 --chdir "$WORK" -o "$WORK/logs/%A_%a.log" \
    "$SCRIPT" "$WORK/src" "$WORK/split.json")
J=${J%%;*}; wait_job "$J"
log_of "${J}_0" | grep -q "^usage: sbatch --array" || fail "no usage line: $(log_of "${J}_0")"
[ "$(state_of "${J}_0")" = FAILED ] || fail "missing argument: $(state_of "${J}_0")"
# --array=0,3 of 0-3 (the range keeps n = 4) and --array=2 with CLOUDSDF_SHARDS=4
expect_list() {  # job task i/n: the task's --list output is shard i/n
    "$BIN" preprocess --list --source "$WORK/src" --split "$WORK/split.json" --data-dir "$DATA" \
        --shard "$2/$3" > "$WORK/want.txt"
    grep -v '^cloudsdf-preprocess:\|^note:' "$WORK/logs/$1.log" | diff - "$WORK/want.txt" >/dev/null ||
        fail "task $1 is not shard $2/$3: $(log_of "$1")"
}
J=$(CLOUDSDF=$BIN CLOUDSDF_ARGS=--list sbatch --parsable --array=0,3 -c 1 --chdir "$WORK" \
    -o "$WORK/logs/%A_%a.log" "$SCRIPT" "$WORK/src" "$WORK/split.json" "$DATA")
J=${J%%;*}
K=$(CLOUDSDF=$BIN CLOUDSDF_ARGS=--list CLOUDSDF_SHARDS=4 sbatch --parsable --array=2 -c 1 \
    --chdir "$WORK" -o "$WORK/logs/%A_%a.log" "$SCRIPT" "$WORK/src" "$WORK/split.json" "$DATA")
K=${K%%;*}
wait_job "$J"; wait_job "$K"
expect_list "${J}_0" 0 4
expect_list "${J}_3" 3 4
expect_list "${K}_2" 2 4
log_of "${J}_3" | grep -q "^note: .*--shards" || fail "no hint for a subset of the range"

# --- the table ------------------------------------------------------------------------
mean() { python3 -c "import sys; v=[float(x) for x in sys.argv[1:]]; print(f'{sum(v)/len(v):.2f}')" "$@"; }
span() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.1f}')" "$1" "$2"; }
resumed_per=$(sed -n 's/.*; \([0-9.]*\) s per converted shape.*/\1/p' <<<"$resumed")
echo
echo "| run | shapes | array tasks (2 at once, 1 CPU each) | wall time, s | s per converted shape | outcome |"
echo "|---|---|---|---|---|---|"
echo "| first submission, --array=0-$((TASKS - 1)) | $SHAPES | $TASKS | $(span "$t0" "$t1") | $(mean "${per_shape[@]}") | task $CANCEL cancelled mid-shape $(span "$t0" "$t_cancel") s in: $((SHAPES - ${#missing[@]})) of $SHAPES shapes written, no temporaries |"
echo "| resubmit --array=$CANCEL, CLOUDSDF_SHARDS=$TASKS | $own | 1 | $(span "$t2" "$t3") | $resumed_per | resumed: ${#missing[@]} done, $((own - ${#missing[@]})) skipped; all $SHAPES written once |"
echo
echo "settings: $SETTINGS; $(nproc) CPUs, $(uname -r), $(date -u +%F)"
echo "PASS"
