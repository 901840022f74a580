#!/usr/bin/env bash
# Times the closed loop (`body.mechanics = elastic`) of two builds of undulate side by side,
# interleaved (old, new, old, new, ...) so that both see the same load, on agar
# (environment.medium = 1) and in water (0): prints each run's solver section of run.json (steps,
# rejected steps, right-hand-side evaluations, the solve's wall time; and where run.json has
# `solver.body`, the rod's path and its own steps, rejected steps and evaluations) and the best of
# ROUNDS.
#
#   bash bench/closed_loop_builds.sh OLD_UNDULATE NEW_UNDULATE [ROUNDS]
#
# (docs/perf/2026-12-24-closed-loop-solver.md). ROUNDS defaults to 3.
set -euo pipefail
old=$1
new=$2
rounds=${3:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for r in $(seq "$rounds"); do
    for medium in 1 0; do
        for b in old new; do
            "${!b}" simulate --set body.mechanics=elastic --set environment.medium=$medium \
                -o "$work/$b" >/dev/null 2>&1
            python3 - "$work/$b/run.json" "$b" "$medium" >>"$work/runs" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))["solver"]
b = s.get("body", {})
rod = f'{b.get("path", "-")}:{b.get("steps", "-")}/{b.get("rejected_steps", "-")}/{b.get("rhs_evaluations", "-")}'
print(sys.argv[2], sys.argv[3], s["steps"], s["rejected_steps"], s["rhs_evaluations"], s["wall_s"], rod)
PY
        done
    done
done
python3 - "$work/runs" <<'PY'
import sys
rows = [l.split() for l in open(sys.argv[1])]
print(f"{'build':<5} {'medium':>6} {'steps':>7} {'rejected':>8} {'rhs':>8} {'best wall (ms)':>15}  rod: path:steps/rejected/rhs")
best = {}
for b, m, steps, rej, rhs, wall, rod in rows:
    key = (b, m)
    best[key] = min(best.get(key, (float("inf"),))[0], float(wall)), steps, rej, rhs, rod
for m in ["1", "0"]:
    for b in ["old", "new"]:
        w, steps, rej, rhs, rod = best[(b, m)]
        print(f"{b:<5} {m:>6} {steps:>7} {rej:>8} {rhs:>8} {w * 1e3:>15.1f}  {rod}")
    print(f"  medium {m}: old / new = {best[('old', m)][0] / best[('new', m)][0]:.2f}x")
PY
