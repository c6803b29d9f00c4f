#!/bin/sh
# The slurm-sbatch profile's cluster-status command: Snakemake runs it with
# a job id (what sbatch --parsable printed: ID or ID;CLUSTER) and reads one
# line, running, success or failed, from sacct's state of the job. A job not
# yet in the accounting database is running; one that ended in any state
# but COMPLETED (FAILED, TIMEOUT, OUT_OF_MEMORY, CANCELLED, PREEMPTED, NODE_FAIL, ...)
# failed. When sacct itself fails three times in a row this exits 1, and
# Snakemake stops with "Failed to obtain job status".
set -u
id=${1%%;*}
tries=0
while ! out=$(sacct -j "$id" -X --noheader --parsable2 --format=State 2>&1); do
  tries=$((tries + 1))
  if [ "$tries" -ge 3 ]; then
    echo "slurm-status.sh: sacct -j $id: $out" >&2
    exit 1
  fi
  sleep 5
done
state=$(printf '%s\n' "$out" | head -n 1 | cut -d ' ' -f 1)
case $state in
  COMPLETED) echo success ;;
  "" | PENDING | RUNNING | REQUEUED | REQUEUE_* | RESIZING | SUSPENDED | COMPLETING | \
    CONFIGURING | STAGE_OUT | SIGNALING) echo running ;;
  *) echo failed ;;
esac
