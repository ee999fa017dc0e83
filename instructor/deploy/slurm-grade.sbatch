#!/usr/bin/env bash
# Grade one lab on a Slurm cluster: one array task per shard, then one merge job.
#
#   sbatch --export=ALL,LAB=04,SUBS=/shared/lab04/submissions,OUT=/shared/lab04/grades,SEED=2026 \
#          --array=1-8 instructor/deploy/slurm-grade.sbatch
#
# Each task grades shard $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT into
# $OUT/shard-K; the last line of this script submits the merge once every task has ended
# well (--dependency=afterok on the whole array). A task that dies (preempted, node lost)
# can simply be resubmitted: `labkit grade` resumes from its journal and grades only what
# is missing. SUBS and OUT must be on a file system every node sees, outside the
# submissions folder for OUT; the same --seed for every task is what makes the merged
# gradebook identical to a single run.
#SBATCH --job-name=labkit-grade
#SBATCH --array=1-8
#SBATCH --cpus-per-task=2
#SBATCH --mem=6G
#SBATCH --time=02:00:00
#SBATCH --output=labkit-grade-%A_%a.log
set -euo pipefail
: "${LAB:?set LAB, e.g. --export=ALL,LAB=04,...}" "${SUBS:?set SUBS}" "${OUT:?set OUT}" "${SEED:?set SEED}"
LABKIT="${LABKIT:-labkit}"          # or the labkit of a venv: LABKIT=/opt/labkit/bin/labkit
K="${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array}"
N="${SLURM_ARRAY_TASK_COUNT:?run this script with sbatch --array}"

"$LABKIT" grade "$SUBS" --lab "$LAB" --out "$OUT/shard-$K" --seed "$SEED" \
    --shard "$K/$N" --workers "${SLURM_CPUS_PER_TASK:-2}" --no-progress

# the first task to start queues the merge, to run after every task of the array succeeded
if [ "$K" = "${SLURM_ARRAY_TASK_MIN:-1}" ]; then
  shards=$(for k in $(seq 1 "$N"); do printf '%s ' "$OUT/shard-$k"; done)
  sbatch --dependency="afterok:${SLURM_ARRAY_JOB_ID}" --job-name=labkit-merge \
      --output="labkit-merge-%j.log" --wrap="$LABKIT grade merge $shards --out $OUT/all && \
      $LABKIT grade export $OUT/all --format canvas --out $OUT/all/canvas.csv && \
      $LABKIT grade export $OUT/all --format moodle --out $OUT/all/moodle.csv"
fi
