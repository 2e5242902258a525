# SLURM profile: `snakemake --profile workflow/profiles/slurm`
# needs the executor plugin: pip install -e ".[slurm]" (snakemake-executor-plugin-slurm).
# Every rule declares threads and resources (mem_mb, runtime in minutes; config `resources`),
# which the plugin turns into sbatch requests. Set your account/partition below or with
# --default-resources slurm_account=... slurm_partition=...
executor: slurm
jobs: 100
latency-wait: 60
retries: 1
rerun-incomplete: true
printshellcmds: true
default-resources:
  slurm_account: ""          # your SLURM account (required on most clusters)
  slurm_partition: ""        # e.g. "standard"; empty: the cluster's default
  mem_mb: 2000
  runtime: 30
  cpus_per_task: 1
