#!/bin/sh
# A local stand-in for a cluster's submit command (sbatch, qsub) for
# Snakemake's generic cluster submission (--cluster "stand_in_submit.sh LOG"):
# it appends the job's rule and job script to LOG, keeps a copy of the job
# script next to LOG, starts the script in the background and prints a job
# id, as a scheduler would.
set -eu
log=$1
script=$2
n=$(($(wc -l < "$log" 2>/dev/null || echo 0) + 1))
cp "$script" "$log.job$n.sh"
rule=$(sed -n 's/.*"rule": *"\([^"]*\)".*/\1/p' "$script" | head -n 1)
echo "$rule $script" >> "$log"
nohup sh "$script" > "$log.job$n.out" 2>&1 &
echo "stand-in-$n"
