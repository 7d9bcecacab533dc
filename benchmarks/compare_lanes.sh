#!/usr/bin/env bash
# One CPU lane of a long `lerobot-index compare`: takes `--runs` values from a queue file and runs them one
# after another, with one torch thread. Start one lane per core on the same queue:
#
#   benchmarks/compare_lanes.sh compare_state OUT STORE QUEUE > lane_a.log 2>&1 &
#   benchmarks/compare_lanes.sh compare_state OUT STORE QUEUE > lane_b.log 2>&1 &
#
# QUEUE holds one `--runs` value per line; runs that share a training stage (an `eval_of` or `stage1_from`
# run and the run it reads) go on one line, so that two lanes never train the same stage. A lane claims a
# line before running it and marks it done once the comparison returns: a lane killed midway (a reboot, a
# job's time limit) leaves its line claimed by a dead process, and the next lane started takes it up again;
# the comparison itself resumes the half-done training from its last checkpoint and keeps finished episodes.
# The claims live in OUTPUT_DIR/lanes/, beside what the comparison writes there; the queue is only read, so
# it can be a file of the clone (benchmarks/compare_state_queue.txt). Lines may be appended while lanes run.
set -uo pipefail
if [ $# -ne 4 ]; then
  echo "usage: $0 CONFIG OUTPUT_DIR RESULTS_DIR QUEUE" >&2
  exit 2
fi
config=$1 out=$2 store=$3 queue=$4
[ -f "$queue" ] || { echo "$queue: no such queue file (one --runs value per line)" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
compare=${LEROBOT_INDEX:-$root/.venv/bin/lerobot-index}  # the clone's own by default
claims="$out/lanes"
mkdir -p "$claims"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONUNBUFFERED=1 HF_HUB_OFFLINE=1 MUJOCO_GL=egl \
  TOKENIZERS_PARALLELISM=false
me="$(cat /proc/sys/kernel/random/boot_id) $$"
export queue claims me

# The first line neither done nor claimed by a live lane (a claim records the boot and the lane's pid).
claim_next() {
  local line boot pid
  while IFS= read -r line; do
    [ -z "$line" ] && continue
    [ -e "$claims/$line.done" ] || [ -e "$claims/$line.failed" ] && continue
    if [ -e "$claims/$line.claim" ]; then
      read -r boot pid < "$claims/$line.claim"
      [ "$boot" = "$(cat /proc/sys/kernel/random/boot_id)" ] && kill -0 "$pid" 2> /dev/null && continue
    fi
    echo "$me" > "$claims/$line.claim"
    echo "$line"
    return
  done < "$queue"
}

while true; do
  runs=$(flock "$claims/.lock" bash -c "$(declare -f claim_next); claim_next")
  [ -z "$runs" ] && break
  echo "=== $(date -u +%FT%TZ) lane $$ runs $runs"
  "$compare" compare "$config" --output-dir "$out" --results-dir "$store" --runs "$runs"
  status=$?
  echo "=== $(date -u +%FT%TZ) lane $$ runs $runs exit $status"
  if [ $status -eq 0 ]; then
    touch "$claims/$runs.done"
    rm -f "$claims/$runs.claim"
  elif [ $status -lt 128 ]; then
    mv "$claims/$runs.claim" "$claims/$runs.failed"  # not taken again until its .failed is removed
  else  # killed by a signal: the claim stays, for the next lane started once this one is gone
    echo "=== lane $$: the comparison was killed (exit $status); stopping" >&2
    exit $status
  fi
done
echo "=== $(date -u +%FT%TZ) lane $$: nothing left in $queue"
