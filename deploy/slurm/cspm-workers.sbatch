#!/bin/bash
# Workers as a Slurm job array against the shared PostgreSQL database: each array
# task is one `cspm worker` on one node, running one job per allocated CPU until the
# time limit. Submit: CSPM_DATABASE_URL=postgres://... sbatch deploy/slurm/cspm-workers.sbatch
# (sbatch passes the environment on; keep the URL out of the script and the logs).
#SBATCH --job-name=cspm-workers
#SBATCH --array=1-8
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
# Slurm sends SIGTERM to the step at the time limit; --signal asks for it 120 s
# early, so running jobs get workers.shutdown_grace_s and are handed back.
#SBATCH --signal=TERM@120
#SBATCH --output=cspm-worker-%A_%a.log
set -euo pipefail
: "${CSPM_DATABASE_URL:?set CSPM_DATABASE_URL to the shared postgres:// URL}"
export CSPM_WORKERS_COUNT="${SLURM_CPUS_PER_TASK:-1}"
# A task killed without warning (node failure, scancel --signal=KILL) loses nothing:
# its leases expire and the other workers rescue its jobs.
exec srun --kill-on-bad-exit=0 "${CSPM_BIN:-cspm}" worker
