#!/usr/bin/env bash
# make test: the whole suite in two parts, each test once.
#   1. the realtime tests (marker `realtime`: a realtime graph, its chain at SCHED_FIFO),
#      alone, one after another: beside other work a newcomer's start, starved of CPU,
#      can stall the chain past the drive's 40 ms watchdog (docs/performance.md);
#   2. everything else on one pytest worker per core (pytest-xdist), a test module per
#      worker at a time, so that a module's scenario fixture runs once.
# Both parts always run; the exit status is 0 only if both passed. Arguments go to both
# (say `-n0` to run part 2 in one process; a -m of your own replaces the parts' split).
set -uo pipefail
cd "$(dirname "$0")/.."
py=.venv/bin/python
case "${1:-}" in
  -h|--help)
    sed -n '2,9p' "$0" | cut -c3-
    echo "usage: scripts/test.sh [PYTEST_ARGS...]   (make test PYTEST_ARGS=...)"
    exit 0 ;;
esac
say() { printf '[test] %s\n' "$*"; }
# pytest's exit status 5 is "no test selected": not a failure of a part, unless both are.
ok() { [ "$1" = 0 ] || [ "$1" = 5 ]; }

say "part 1 of 2: the realtime tests, alone"
"$py" -m pytest -m realtime "$@"
first=$?
say "part 2 of 2: the other tests, one worker per core"
"$py" -m pytest -n auto --dist loadfile -m "not realtime" "$@"
second=$?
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
