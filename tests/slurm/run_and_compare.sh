#!/usr/bin/env bash
# `make test-slurm`: one case through a real SLURM cluster, the same targets locally, the K
# tensors compared. Needs root on this machine (tests/slurm/setup_local_slurm.sh starts a
# one-node cluster); takes ~5-10 min on 2 cores.
#
#   tests/slurm/run_and_compare.sh            # WORK=/tmp/flowup-test-slurm by default
#
# $WORK/slurm   snakemake --profile profiles/slurm  (partition debug, account flowup)
# $WORK/local   snakemake --cores 2
# $WORK/sacct.txt  the accounting of the SLURM run (jobs and their steps)
# The script holds /tmp/flowup-heavy.lock for both runs (shared machine: heavy jobs queue).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/../.." && pwd)
VENV=${VENV:-$ROOT/.venv}
WORK=${WORK:-/tmp/flowup-test-slurm}
LOCK=${FLOWUP_HEAVY_LOCK-/tmp/flowup-heavy.lock}   # set it empty to run without
CASE=A
SNAPS="01 02"                  # tests/slurm/cases.yaml: two load levels
# one hold of the lock for both runs (setup first: it is light and may need apt)
if [ -n "$LOCK" ] && [ -z "${FLOWUP_HEAVY_LOCK_HELD:-}" ]; then
  "$ROOT/tests/slurm/setup_local_slurm.sh"
  echo "waiting for $LOCK ..."
  FLOWUP_HEAVY_LOCK_HELD=1 exec flock "$LOCK" "$0" "$@"
fi
export OMP_NUM_THREADS=1 HDF5_USE_FILE_LOCKING=FALSE
export PATH="$VENV/bin:$PATH"  # the batch jobs inherit it (--export=ALL)

targets=()
for s in $SNAPS; do targets+=("results/$CASE/upscale/K_$s.h5"); done

"$ROOT/tests/slurm/setup_local_slurm.sh"

prepare() {  # a fresh copy of the workflow with the test config
  rm -rf "$1"
  mkdir -p "$1/config"
  cp -r "$ROOT/Snakefile" "$ROOT/workflow" "$ROOT/liggghts_templates" "$ROOT/profiles" "$1/"
  [ -d "$ROOT/config/biot" ] && cp -r "$ROOT/config/biot" "$1/config/"
  cp "$ROOT/tests/slurm/cases.yaml" "$1/config/cases.yaml"
}

# --- SLURM run: what a user edits in profiles/slurm/config.yaml: partition and account ----
prepare "$WORK/slurm"
sed -i -e 's|^  # slurm_partition: .*|  slurm_partition: "debug"|' \
       -e 's|^  # slurm_account: .*|  slurm_account: "flowup"|' "$WORK/slurm/profiles/slurm/config.yaml"
grep -q 'slurm_partition: "debug"' "$WORK/slurm/profiles/slurm/config.yaml"
start=$(date +%Y-%m-%dT%H:%M:%S)
t0=$(date +%s)
# status every 10 s instead of 40 (short test jobs); keep the job logs; efficiency report
if ! (cd "$WORK/slurm" && nice snakemake --profile profiles/slurm \
        --slurm-init-seconds-before-status-checks 10 --slurm-keep-successful-logs \
        --slurm-efficiency-report --slurm-efficiency-report-path "$WORK/efficiency" \
        "${targets[@]}") >"$WORK/slurm.log" 2>&1; then
  tail -n 60 "$WORK/slurm.log"
  echo "SLURM run failed: $WORK/slurm.log" >&2
  exit 1
fi
grep -E "^rule |submitted to the cluster|steps \(100%\) done" "$WORK/slurm.log" | sort | uniq -c | sort -rn || true
t1=$(date +%s)

# Comment = the plugin's rule and wildcards (JobName is the workflow run id)
fmt=JobID%8,Comment%36,State%10,AllocCPUS%5,NTasks%6,ReqMem%8,MaxRSS%10,Elapsed%10,TotalCPU%10
{
  echo "# sacct -S $start (jobs, -X)"
  sacct -X -S "$start" -o "$fmt"
  echo "# sacct -S $start (steps: batch = the job's Snakemake, with the rule's Python for MPI jobs;"
  echo "#   .0 = the srun step: the rule's Python, or LIGGGHTS on the ranks for MPI jobs)"
  sacct -S "$start" -o "$fmt"
} | tee "$WORK/sacct.txt"

# --- the same targets locally ---------------------------------------------------------------
prepare "$WORK/local"
(cd "$WORK/local" && nice snakemake --cores 2 "${targets[@]}") >"$WORK/local.log" 2>&1 \
  || { echo "local run failed: $WORK/local.log" >&2; exit 1; }
t2=$(date +%s)

echo "wall time: SLURM run $((t1 - t0)) s, local run $((t2 - t1)) s (lock held, waiting not counted)"
python "$ROOT/tests/slurm/compare_k.py" "$WORK/slurm/results" "$WORK/local/results"
