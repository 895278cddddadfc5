#!/bin/bash
# Auto-stop measurement (docs/results/auto-stop.md): solar star, 1e6 Msun, KS a* = 0, the
# N = 2000 star STAR_FILE, beta = 1, 2, 6 from inputs/paper/solar_star.nml, outputs every
# 0.125 d to 2.5 d, one run at a time, 1 thread, under nice:
#   OUT/b<beta>_tight  run.stop_when_frozen with freeze_tolerance = 1e-9 (never met: the
#                      changes at every output are logged, the run goes on to 2.5 d)
#   OUT/b<beta>_def    the default freeze_tolerance and freeze_interval: stops by itself
#   OUT/cpu_b<beta>_{stop,off}  the default test and no test, interleaved, under /usr/bin/time
# Then: ./tdek python benchmarks/auto_stop_summary.py OUT
# usage: benchmarks/auto_stop.sh STAR_FILE OUT
set -u
star=$1; root=$2
cd "$(dirname "$0")/.."
mkdir -p "$root"
run() {   # run OUT BETA EXTRA_SET...
  local out=$1 b=$2; shift 2
  OMP_NUM_THREADS=1 /usr/bin/time -f "cpu_user_s=%U cpu_sys_s=%S wall_s=%e" nice ./tdek engine \
    inputs/paper/solar_star.nml --set run.output_dir="'$out'" --set run.overwrite=.true. \
    --set orbit.beta="$b" --set star.ic_file="'$star'" --set run.dt_output=0.125 "$@" > "$out.log" 2>&1
  echo "rc=$?" >> "$out.log"
}
for b in 1 2 6; do
  run "$root/b${b}_tight" $b --set run.stop_when_frozen=.true. --set run.freeze_tolerance=1e-9
  run "$root/b${b}_def" $b --set run.stop_when_frozen=.true.
done
for b in 1 2 6; do
  run "$root/cpu_b${b}_stop" $b --set run.stop_when_frozen=.true.
  run "$root/cpu_b${b}_off" $b --set run.stop_when_frozen=.false.
done
