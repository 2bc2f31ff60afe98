#!/bin/bash
# A sweep split over a Slurm job array, one shard per array task (one GPU
# each), then merged by a dependent job.
#
#   jid=$(sbatch --parsable configs/cluster/slurm-sweep.sbatch)
#   sbatch --dependency=afterok:$jid --wrap "hexsweep merge out/landscape-kf"
#
# hexsweep reads SLURM_ARRAY_TASK_ID with SLURM_ARRAY_TASK_MIN/MAX (or
# SLURM_ARRAY_TASK_COUNT) and runs shard K = ID - MIN of N = MAX - MIN + 1,
# writing out/landscape-kf/shard-K-of-N/. Shards are contiguous id ranges, so
# any array size works; a failed or preempted task is rerun alone: --resume
# continues it from its last durable chunk (or starts it if it never ran).
#SBATCH --job-name=hexsweep
#SBATCH --array=0-7
#SBATCH --gpus-per-task=1
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=hexsweep-%A_%a.log

set -euo pipefail
srun hexsweep sweep configs/landscape-kf.toml --out out/landscape-kf --backend auto --yes --resume
