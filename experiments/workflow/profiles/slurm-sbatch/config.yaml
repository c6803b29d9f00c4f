# Snakemake 7.x profile for Slurm through the generic cluster submission
# (--cluster): Snakemake writes one job script per job and runs this sbatch
# line on it. Every rule declares threads, mem_mb and runtime (minutes), the
# values of --cpus-per-task, --mem and --time. A job's state comes from
# slurm-status.sh (sacct: running, success or failed, so that a job Slurm
# killed, at its time limit or for memory, counts as failed); on Ctrl-C
# Snakemake cancels the submitted jobs with scancel. For another scheduler
# (qsub, bsub) change the three lines. The test workflow_cluster
# (tests/workflow/test_workflow.py) runs this profile with local stand-ins
# for sbatch, sacct and scancel.
#   snakemake --profile experiments/workflow/profiles/slurm-sbatch \
#     -s experiments/workflow/Snakefile --configfile studies/robustness.yaml
cluster: "mkdir -p slurm-logs && sbatch --parsable --job-name=blend-{rule} --cpus-per-task={threads} --mem={resources.mem_mb} --time={resources.runtime} --output=slurm-logs/%j.out"
cluster-status: slurm-status.sh
cluster-cancel: scancel
jobs: 100
latency-wait: 60
keep-going: true
rerun-incomplete: true
