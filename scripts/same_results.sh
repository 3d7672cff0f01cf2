#!/usr/bin/env bash
# Do a restructuring's results stay byte for byte what they were?
#
#     bash scripts/same_results.sh <git revision>      # e.g. main~3; about 6 minutes
#
# Runs the quick paper and beyond reproductions (experiment=quick, beyond=quick, short
# rollouts, the shipped library and model) once at <revision> (in a temporary worktree) and
# once on the working tree, then compares every CSV, figure and report line but the header
# (which names the git revision and the date). Exit status 0: everything is identical.
set -euo pipefail
base=${1:?usage: bash scripts/same_results.sh <git revision>}
repo=$(git rev-parse --show-toplevel)
work=$(mktemp -d)
trap 'git -C "$repo" worktree remove --force "$work/base" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git -C "$repo" worktree add --detach -q "$work/base" "$base"
fast="evaluator=serial sim.duration=0.5 sim.startup=0.1 sim.settle=0.05"
# both trees use the working tree's models (the expanded one trained first if missing)
expanded=$(cd "$repo" && python -c "from dcgait.registry import EXPANDED_MODEL, expanded_model
print(expanded_model(EXPANDED_MODEL))")
data="checkpoint=$repo/dcgait/data/model.pt library.path=$repo/dcgait/data/library.json"
run() {  # run <tree> <out>
    (cd "$1" && PYTHONPATH="$1" python -m dcgait reproduce stages=[paper] experiment=quick \
        experiment.fresh_rollouts=3 train.epochs=5 $data cache="$2/cache/ga.json" \
        hydra.run.dir="$2/paper" $fast > "$2.paper.log" 2>&1 \
     && PYTHONPATH="$1" python -m dcgait reproduce stages=[beyond] beyond=quick $data \
        expanded_checkpoint="$expanded" cache="$2/cache/ga.json" hydra.run.dir="$2/beyond" $fast > "$2.beyond.log" 2>&1) \
        || { echo "the run in $1 failed; its log: $2.*.log" >&2; tail -3 "$2".*.log >&2; exit 1; }
}
run "$work/base" "$work/before"
run "$repo" "$work/after"
status=0
for f in $(cd "$work/before" && find paper beyond -type f \( -name '*.csv' -o -name '*.png' \
        -o -name '*.txt' \) | sort); do
    cmp -s "$work/before/$f" "$work/after/$f" || { echo "differs: $f"; status=1; }
done
for r in paper/report.md beyond/report.md; do
    diff -q <(tail -n +4 "$work/before/$r") <(tail -n +4 "$work/after/$r") > /dev/null \
        || { echo "differs: $r"; status=1; }
done
[ $status -eq 0 ] && echo "identical to $base: every CSV, figure and report of the quick runs"
exit $status
