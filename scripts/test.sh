#!/usr/bin/env bash
# make test: the whole suite in two parts that run at the same time, each test once.
#   1. the realtime tests (marker `realtime`: a realtime graph, its chain at SCHED_FIFO),
#      one after another, at normal priority; their output is shown as it comes;
#   2. everything else on one pytest worker per core (pytest-xdist, a test module per
#      worker at a time, so that a module's scenario fixture runs once), at the lowest
#      CPU priority (nice 19): it takes only the CPU the realtime tests leave, so that
#      their own processes (the test's probe, the planner) are never starved
#      (docs/performance.md). Its output follows part 1's.
# Both parts always run; the exit status is 0 only if both passed. Arguments go to both
# (say `-n0` to run part 2 in one process; a -m of your own replaces the parts' split).
set -uo pipefail
cd "$(dirname "$0")/.."
py=.venv/bin/python
case "${1:-}" in
  -h|--help)
    sed -n '2,11p' "$0" | cut -c3-
    echo "usage: scripts/test.sh [PYTEST_ARGS...]   (make test PYTEST_ARGS=...)"
    exit 0 ;;
esac
say() { printf '[test] %s\n' "$*"; }
# pytest's exit status 5 is "no test selected": not a failure of a part, unless both are.
ok() { [ "$1" = 0 ] || [ "$1" = 5 ]; }

mkdir -p build
log=build/test-part2.log
say "part 2 of 2 (the other tests, one worker per core, nice 19) starts beside part 1; its output: $log, shown after part 1's"
# (env --default-signal: a script's background command starts with SIGINT ignored; so that
# Ctrl-C, which reaches the whole process group, stops part 2 as it stops part 1)
# (--no-loadscope-reorder: modules in collection order, the long scenarios of
# tests/integration first and the many short unit modules after them to fill the cores;
# xdist's own order, most tests first, left the long ones for the end, one core idle)
nice -n 19 env --default-signal=INT "$py" -m pytest -n auto --dist loadfile \
  --no-loadscope-reorder -m "not realtime" "$@" > "$log" 2>&1 &
part2=$!
trap 'wait "$part2"; cat "$log"; exit 130' INT
say "part 1 of 2: the realtime tests, one after another"
"$py" -m pytest -m realtime "$@"
first=$?
kill -0 "$part2" 2>/dev/null && say "waiting for part 2 (its progress: $log)"
wait "$part2"
second=$?
trap - INT
say "part 2 of 2: the other tests"
cat "$log"
if [ "$first" = 5 ] && [ "$second" = 5 ]; then
  say "no test selected in either part"
  exit 5
fi
if ok "$first" && ok "$second"; then
  say "both parts passed"
  exit 0
fi
say "failed: realtime part exit $first, other part exit $second"
exit 1
