#!/usr/bin/env bash
# Per-frame wall and CPU time of `radartrack estimate` on the RadarTrack profile (or CFG), start-up left
# out: (T40 − T1)/39 of a 40-frame and a 1-frame capture of the walk scene, RUNS times, medians printed.
#
#   scripts/bench-estimate-time.sh RADARTRACK_BINARY RUNS [PREFIX [CFG [SCENE]]]
#
# PREFIX runs each estimate under a command, e.g. "taskset -c 0" for one core ("" for none). CFG is
# a .cfg to simulate instead of the RadarTrack profile, SCENE a scene other than walk. CPU time is perf's
# task-clock (Debian's linux-perf). Timings on a shared machine are noisy: quote the load (uptime).
set -euo pipefail
bin=$1
runs=$2
prefix=${3:-}
cfg=${4:-}
scene=${5:-walk}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
for n in 1 40; do
  "$bin" simulate --scene "$scene" --frames "$n" ${cfg:+--cfg "$cfg"} --out "$dir/rt$n" >/dev/null 2>&1
done
for _ in $(seq 1 "$runs"); do
  line=""
  for n in 1 40; do
    start=$(date +%s.%N)
    # shellcheck disable=SC2086
    $prefix perf stat -x, -e task-clock -o "$dir/stat.txt" "$bin" estimate "$dir/rt$n/adc_data.bin" \
      --cfg "$dir/rt$n/capture.cfg" --out "$dir/t.csv" --force >/dev/null 2>&1
    end=$(date +%s.%N)
    line="$line $(echo "($end - $start) * 1000" | bc -l) $(grep task-clock "$dir/stat.txt" | cut -d, -f1)"
  done
  echo "$line"
done | python3 -c '
import statistics as st, sys
runs = [[float(x) for x in l.split()] for l in sys.stdin]
wall = [(r[2] - r[0]) / 39 for r in runs]
cpu = [(r[3] - r[1]) / 39 for r in runs]
print("wall %.2f ms, CPU %.2f ms per frame: medians of %d runs (wall %.2f-%.2f)"
      % (st.median(wall), st.median(cpu), len(runs), min(wall), max(wall)))'
