#!/bin/bash
# Slurm batch script: one sadfor study over 8 nodes, one MPI rank per node, each rank running its
# share of the evaluations on all the node's cores. Submit from the repository root:
#   sbatch scripts/slurm/study.sbatch studies/bench_parallel.json out/bench_parallel
# COMMAND=uq or COMMAND=optimize runs a uq file or a multistart optimization the same way:
#   COMMAND=uq sbatch scripts/slurm/study.sbatch studies/uq_76mm_subset.json out/uq_76mm_subset
# A job that is killed or times out keeps every finished evaluation in OUT/evaluations.log;
# submitting it again with RESUME=1 finishes it without repeating any:
#   RESUME=1 sbatch scripts/slurm/study.sbatch studies/bench_parallel.json out/bench_parallel
#SBATCH --job-name=sadfor-study
#SBATCH --nodes=8
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --time=02:00:00
#SBATCH --output=sadfor-study-%j.out
set -euo pipefail
command="${COMMAND:-study}"
study="$1"
out="$2"
resume=()
[ "${RESUME:-0}" = 1 ] && resume=(--resume)
# --out must be on a file system that rank 0's node can write and that survives the job.
mkdir -p "$(dirname "$out")"
srun --mpi=pmix build/sadfor-mpi "$command" "$study" --out "$out" --threads "$SLURM_CPUS_PER_TASK" --quiet "${resume[@]}"
