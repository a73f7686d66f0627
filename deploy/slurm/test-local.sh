#!/usr/bin/env bash
# The Slurm job array tested for real on this machine (issue 27): install Debian's
# slurm-wlm and munge, start munged, slurmctld and slurmd on localhost (one node, its
# cores), submit the bundled single-burn study (problems/fermi-2022-appendix-a-mc.toml,
# 1200 trials) as a 4-task array plus the dependent merge, run the same study on one
# machine, and compare the merged trials.csv with the one-machine trials.csv byte for
# byte (SHA-256). Also checks that the merge refuses a shard set with a gap, naming the
# missing shard. Prints the job ids, wall times and checksums; exits 1 on a mismatch.
#
#   bash deploy/slurm/test-local.sh            # as root, from the repository (minutes)
#
# Environment: APSIS (default target/release/apsis, built if missing), WORK (default
# target/slurm-test), TRIALS (default: the file's 1200). The daemons it started are
# stopped at the end, by their pid files. Not part of `.ci/run`: it installs system
# packages and starts daemons (about 2 minutes on the 2-core machine).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT="$PWD"
PROBLEM="$ROOT/problems/fermi-2022-appendix-a-mc.toml"
N=4
WORK="$(realpath -m "${WORK:-target/slurm-test}")"
APSIS="$(realpath -m "${APSIS:-target/release/apsis}")"
[[ $EUID -eq 0 ]] || { echo "run as root (it installs packages and starts daemons)"; exit 2; }

if [[ ! -x "$APSIS" ]]; then cargo build --release --bin apsis; fi
if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null
fi
echo "slurm-wlm $(dpkg-query -W -f '${Version}' slurm-wlm), munge $(dpkg-query -W -f '${Version}' munge)"

# --- munge: a key, and the daemon as its own user ---------------------------------
if [[ ! -s /etc/munge/munge.key ]]; then
  mungekey --create --force 2>/dev/null || dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key 2>/dev/null
fi
mkdir -p /run/munge /var/log/munge /var/lib/munge
chown munge:munge /etc/munge/munge.key /run/munge /var/log/munge /var/lib/munge
chmod 0400 /etc/munge/munge.key
STARTED=()
if ! munge -n >/dev/null 2>&1 </dev/null; then
  runuser -u munge -- /usr/sbin/munged
  STARTED+=(/run/munge/munged.pid)
fi

# --- slurm: one node, this host, as `slurmd -C` describes it ------------------------
HOST="$(hostname -s)"
NODE="$(slurmd -C | head -1)"
mkdir -p /etc/slurm /var/lib/slurm/slurmctld /var/lib/slurm/slurmd /var/log/slurm
cat > /etc/slurm/slurm.conf <<CONF
# Written by deploy/slurm/test-local.sh: a one-node cluster on localhost.
ClusterName=apsis-local
SlurmctldHost=$HOST
SlurmUser=root
AuthType=auth/munge
StateSaveLocation=/var/lib/slurm/slurmctld
SlurmdSpoolDir=/var/lib/slurm/slurmd
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
MinJobAge=3600
$NODE State=UNKNOWN
PartitionName=local Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
CONF
stop() {
  for pidfile in /run/slurmd.pid /run/slurmctld.pid "${STARTED[@]}"; do
    if [[ -s "$pidfile" ]]; then kill "$(cat "$pidfile")" 2>/dev/null || true; fi
  done
}
if [[ -s /run/slurmctld.pid ]] && kill -0 "$(cat /run/slurmctld.pid)" 2>/dev/null; then
  echo "a slurmctld is already running (pid $(cat /run/slurmctld.pid)): stop it first"; exit 2
fi
trap stop EXIT
slurmctld -c   # -c: a clean start, no jobs kept from an earlier run
slurmd
for _ in $(seq 60); do
  state="$(sinfo -h -n "$HOST" -o %t 2>/dev/null || true)"
  [[ "$state" == idle* ]] && break
  sleep 1
done
sinfo

# --- the array and the merge ----------------------------------------------------------
rm -rf "$WORK"; mkdir -p "$WORK"
export APSIS TRIALS="${TRIALS:-}"
t0=$(date +%s.%N)
# One core per task, so the node runs two shards at a time.
ids="$(deploy/slurm/submit.sh "$PROBLEM" "$N" "$WORK/slurm" --cpus-per-task=1)"
echo "$ids"
array="$(sed -n 's/.*array_job=\([0-9]*\).*/\1/p' <<<"$ids")"
merge="$(sed -n 's/.*merge_job=\([0-9]*\).*/\1/p' <<<"$ids")"
while :; do
  st="$(scontrol show job "$merge" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')"
  case "$st" in
    COMPLETED) break ;;
    FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY)
      echo "merge job $merge: $st"; tail -n 20 "$WORK"/slurm/*.out; exit 1 ;;
  esac
  sleep 2
done
t1=$(date +%s.%N)
echo "--- jobs"
for j in $(seq 1 "$N"); do
  scontrol show job "${array}_$j" | tr ' ' '\n' | grep -E '^(JobId|ArrayTaskId|JobState|RunTime|StartTime|EndTime)=' | paste -sd' '
done
scontrol show job "$merge" | tr ' ' '\n' | grep -E '^(JobId|JobState|RunTime|StartTime|EndTime)=' | paste -sd' '
printf 'slurm: submission to merged result %.1f s wall\n' "$(echo "$t1 - $t0" | bc)"

# --- the merge refuses a gap, naming the missing shard --------------------------------
set +e
gap="$("$APSIS" montecarlo-merge "$WORK/slurm/shard-1/trials-shard-1-of-4.csv" \
  "$WORK/slurm/shard-2/trials-shard-2-of-4.csv" "$WORK/slurm/shard-4/trials-shard-4-of-4.csv" \
  -o "$WORK/gap" --quiet 2>&1)"
code=$?
set -e
echo "merge of shards 1, 2, 4: exit $code: $gap"
[[ $code -eq 2 && "$gap" == *"3/4"* ]] || { echo "FAIL: the gap was not refused naming 3/4"; exit 1; }

# --- one machine ----------------------------------------------------------------------
EXTRA=(); [[ -n "$TRIALS" ]] && EXTRA=(--trials "$TRIALS")
t2=$(date +%s.%N)
"$APSIS" montecarlo "$PROBLEM" -o "$WORK/one" --quiet "${EXTRA[@]}"
t3=$(date +%s.%N)
printf 'one machine: %.1f s wall\n' "$(echo "$t3 - $t2" | bc)"

echo "--- checksums (SHA-256)"
a="$(sha256sum "$WORK/slurm/merged/trials.csv" | cut -d' ' -f1)"
b="$(sha256sum "$WORK/one/trials.csv" | cut -d' ' -f1)"
echo "merged     $a  $WORK/slurm/merged/trials.csv"
echo "one-machine $b  $WORK/one/trials.csv"
echo "rows: $(grep -vc '^#' "$WORK/one/trials.csv") lines (header + trials)"
if [[ "$a" == "$b" ]]; then echo "PASS: byte-identical"; else echo "FAIL: the merged trials differ"; exit 1; fi
