# Snakemake 7.x profile for Slurm through the generic cluster submission
# (--cluster): Snakemake writes one job script per job and runs this sbatch
# line on it; the job script tells Snakemake when the job ends. Works with
# any Snakemake 7 and any scheduler with a submit command (qsub, bsub: change
# the line). The test tests/workflow/test_workflow.py runs the same path with
# a local stand-in for sbatch.
#   snakemake --profile experiments/workflow/profiles/slurm-sbatch \
#     -s experiments/workflow/Snakefile --configfile studies/robustness.yaml
cluster: "mkdir -p slurm-logs && sbatch --parsable --job-name=blend-{rule} --cpus-per-task={threads} --mem={resources.mem_mb} --time={resources.runtime} --output=slurm-logs/%j.out"
jobs: 100
latency-wait: 60
keep-going: true
rerun-incomplete: true
