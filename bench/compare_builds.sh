#!/usr/bin/env bash
# Times two builds of undulate side by side on this machine, interleaved (old, new, old, new, ...)
# so that both see the same load: the default solve, the ensemble without and with the sweeps'
# samples, and a whole sweep with its metrics. Prints the best time of each and the ratio.
#
#   bash bench/compare_builds.sh OLD_DIR NEW_DIR [ROUNDS]
#
# Each DIR holds a release `undulate` binary and the examples `profile_solve` and
# `profile_ensemble` (`cargo build --release --workspace --features examples --examples`, then copy
# target/release/undulate and target/release/examples/profile_* into it). ROUNDS defaults to 5.
set -euo pipefail
old=$1
new=$2
rounds=${3:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat >"$work/sweep.toml" <<'EOF'
[parameters]
"coupling.gap" = { from = 0.03, to = 0.07, step = 0.0001 }
EOF

now() { date +%s.%N; }
# best_of NAME COMMAND...: runs COMMAND once and appends its wall time to $work/NAME.
time_it() {
    local name=$1
    shift
    local t0 t1
    t0=$(now)
    "$@" >/dev/null 2>&1
    t1=$(now)
    echo "$t1 - $t0" | bc -l >>"$work/$name"
}

for r in $(seq "$rounds"); do
    for b in old new; do
        dir=${!b}
        time_it "solve.$b" "$dir/profile_solve" 20 1e-6 1e-9
        time_it "steps.$b" "$dir/profile_ensemble" 64 2
        time_it "samples.$b" "$dir/profile_ensemble" 64 4001
        rm -f "$work/out.parquet" "$work/out.parquet.json"
        rm -rf "$work/out.parquet.parts"
        time_it "sweep.$b" "$dir/undulate" sweep "$work/sweep.toml" --out "$work/out.parquet" --quiet
    done
done

echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $rounds rounds, best of each"
printf '%-34s %10s %10s %8s\n' measurement old new new/old
for m in solve steps samples sweep; do
    o=$(sort -g "$work/$m.old" | head -1)
    n=$(sort -g "$work/$m.new" | head -1)
    case $m in
        solve) what="default solve x20 (DOP853, rtol 1e-6)" ;;
        steps) what="ensemble, 64 runs, no samples" ;;
        samples) what="ensemble, 64 runs, 4001 samples" ;;
        sweep) what="sweep, 401 runs with metrics" ;;
    esac
    printf '%-34s %9.3fs %9.3fs %8.3f\n' "$what" "$o" "$n" "$(echo "$n / $o" | bc -l)"
done
