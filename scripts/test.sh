#!/usr/bin/env bash
# The whole test suite, from a clean clone: bash scripts/test.sh [--fast] [pytest args]
# --fast: the quick loop while editing, without the slow, integration and linter tiers (setup.cfg).
fast=0
args=()
for arg in "$@"; do
  if [ "$arg" = "--fast" ]; then fast=1; else args+=("$arg"); fi
done
# ROSS (ross-rotordynamics 2.3.0, in .venv-ross) for test/test_ross_tvms.py, made in the
# background while the project's environment is set up (under a minute the first time).
if [ "$fast" = 0 ]; then
  ross_log="$(mktemp)"
  bash "$(dirname "${BASH_SOURCE[0]}")/ross_venv.sh" >"$ross_log" 2>&1 &
  ross_pid=$!
fi
source "$(dirname "${BASH_SOURCE[0]}")/_venv.sh"
cd "$ROOT"
# Both tiers run on two pytest-xdist workers, a test file each at a time (a file's module fixtures
# stay in one process): much of the suite waits on other processes (rigs in real time, DDS
# discovery, a browser), and one process kept one of the two cores busy. GEAR_RIG_TEST_WORKERS=0
# runs the tests in this process.
if [ "$fast" = 1 ]; then  # nothing to install: the browser test is in the integration tier
  exec python -m pytest -n "${GEAR_RIG_TEST_WORKERS:-2}" --dist loadfile --durations=15 \
    -m "not slow and not integration and not linter" ${args[@]+"${args[@]}"}
fi
# Debian's Chromium for the web viewer test (test/test_viewer_web.py), where it is missing and
# this user can install packages; elsewhere that test is skipped and says why.
if ! command -v chromium >/dev/null 2>&1 && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "gear_rig_sim: installing Debian's chromium for the browser test ..." >&2
  { apt-get install -y -q chromium >/dev/null 2>&1 \
    || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null 2>&1; }; } \
    || echo "gear_rig_sim: chromium did not install; the browser test will be skipped" >&2
fi
if ! wait "$ross_pid"; then
  grep -v "^/" "$ross_log" >&2
  echo "gear_rig_sim: ROSS's environment did not install; test_ross_tvms.py will fail" >&2
fi
rm -f "$ross_log"
exec python -m pytest -n "${GEAR_RIG_TEST_WORKERS:-2}" --dist loadfile --durations=15 ${args[@]+"${args[@]}"}
