#!/bin/bash
# Run after every array task has ended (afterany: also when some failed):
#   sbatch --dependency=afterany:<array job id> merge.sbatch
# `etde merge` lists missing and failed points and NaN-fills them.
#SBATCH --job-name=etde-merge
#SBATCH --output=logs/etde-merge-%j.out
set -u
etde merge results -o results/merged.h5
