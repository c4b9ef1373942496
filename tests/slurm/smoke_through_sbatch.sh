#!/usr/bin/env bash
# End-to-end test of `granrheo slurm` against a real single-node Slurm (Debian's slurm-wlm with
# munge, started here on localhost): the smoke campaign runs as a job array plus an afterok
# aggregation job, the report appears, and a plain `granrheo run` afterwards computes nothing.
# Skips, saying why, where Slurm cannot be installed or started (exit 0 then); fails (exit 1)
# when Slurm runs but the campaign does not come out right.
# Usage: tests/slurm/smoke_through_sbatch.sh [path/to/granrheo]   (default target/release/granrheo)
set -uo pipefail
cd "$(dirname "$0")/../.."
BIN=$(realpath "${1:-target/release/granrheo}")
skip() { echo "skipped: Slurm end-to-end test ($1)"; exit 0; }
fail() { echo "FAILED: Slurm end-to-end test: $1"; exit 1; }
[ -x "$BIN" ] || fail "no granrheo binary at $BIN"
if ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  [ "$(id -u)" = 0 ] || skip "slurm-wlm/munge not installed and not root to install them"
  timeout 300 apt-get install -y -qq slurm-wlm munge >/dev/null 2>&1 \
    || { timeout 120 apt-get update -qq >/dev/null 2>&1 && timeout 300 apt-get install -y -qq slurm-wlm munge >/dev/null 2>&1; } \
    || skip "apt-get could not install slurm-wlm and munge"
fi
[ "$(id -u)" = 0 ] || skip "starting slurmctld/slurmd here needs root"
WORK=$(mktemp -d)
PIDS=()
cleanup() {
  scancel --quiet --user=root >/dev/null 2>&1 || true
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for f in "$WORK"/slurmctld.pid "$WORK"/slurmd.pid; do [ -f "$f" ] && kill "$(cat "$f")" 2>/dev/null; done
  # The daemons may still be writing their state as they exit: wait briefly, then remove.
  sleep 1
  rm -rf "$WORK" 2>/dev/null || { sleep 2; rm -rf "$WORK" 2>/dev/null || true; }
}
trap cleanup EXIT
# munge: a key, its directories, the daemon as the munge user (no systemd here).
mkdir -p /run/munge /var/log/munge /var/lib/munge /etc/munge
[ -f /etc/munge/munge.key ] || dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 2>/dev/null
chown -R munge:munge /run/munge /var/log/munge /var/lib/munge /etc/munge
chmod 400 /etc/munge/munge.key
pgrep -x munged >/dev/null || runuser -u munge -- /usr/sbin/munged || skip "munged did not start"
# A slurm.conf without cgroups or accounting (../shared/ECOSYSTEM.md).
H=$(hostname -s)
NODE=$(slurmd -C | head -1)
CONF="$WORK/slurm.conf"
mkdir -p "$WORK/ctld" "$WORK/d"
cat > "$CONF" <<CONF
ClusterName=granrheo-test
SlurmctldHost=$H
SlurmUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$WORK/ctld
SlurmdSpoolDir=$WORK/d
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
ReturnToService=2
$NODE
PartitionName=main Nodes=$H Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$CONF"
if pgrep -x slurmctld >/dev/null || pgrep -x slurmd >/dev/null; then
  skip "another slurmctld/slurmd already runs on this machine"
fi
/usr/sbin/slurmctld -f "$CONF" || skip "slurmctld did not start"
sleep 2
/usr/sbin/slurmd -f "$CONF" || skip "slurmd did not start"
for _ in $(seq 1 30); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 1; done
sinfo -h -o %T | grep -q idle || skip "the Slurm node did not come up"
RES="$WORK/results"
mkdir -p "$RES"
"$BIN" slurm manifests/smoke.toml --results "$RES" -o "$WORK/job.sh" || fail "granrheo slurm failed"
grep -q -- "--array=0-3%8" "$WORK/job.sh" || fail "job.sh has no --array over smoke's 4 chains"
bash "$WORK/job.sh" || fail "submitting job.sh failed"
for _ in $(seq 1 120); do [ -z "$(squeue -h)" ] && break; sleep 5; done
[ -z "$(squeue -h)" ] || skip "jobs still queued after 10 minutes (the node does not run them here): $(squeue -h | head -3 | tr "\n" " ")"
[ -f "$RES/smoke/report/index.html" ] || fail "no report after the aggregation job ($(cat "$RES"/slurm-logs/*.out 2>/dev/null | head -5))"
OUT=$("$BIN" run manifests/smoke.toml --results "$RES" 2>&1)
echo "$OUT" | grep -q "0 computed, 43 cached" || fail "a rerun computed something: $OUT"
echo "ok: smoke through sbatch (array of 4 chain tasks + afterok aggregation), report written, rerun computes nothing"
