# Snakemake 7.x profile for Slurm through Snakemake's own Slurm support
# (--slurm, Snakemake >= 7.19): every job becomes an sbatch job with
# --cpus-per-task = the rule's threads, --mem = its mem_mb (estimated from the
# case's vertex counts, docs/studies.md), -t = its runtime (minutes).
#   snakemake --profile experiments/workflow/profiles/slurm \
#     -s experiments/workflow/Snakefile --configfile studies/robustness.yaml
# Set the account and partition of your cluster below (or on the command
# line: --default-resources slurm_account=... slurm_partition=...).
slurm: true
jobs: 100
latency-wait: 60
keep-going: true
rerun-incomplete: true
default-resources:
  - slurm_account=CHANGE_ME
  - slurm_partition=CHANGE_ME
