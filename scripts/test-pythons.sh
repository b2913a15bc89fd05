#!/usr/bin/env bash
# Before a release: a fresh clone of HEAD set up and tested under each promised Python (3.11,
# 3.12, 3.13: setup.py python_requires), one line per version. Not part of CI (minutes per
# version). Interpreters: python3.X on PATH, else pyenv's installed versions (whose shims only
# run a version that is activated).
#   bash scripts/test-pythons.sh            # every promised version found here
#   bash scripts/test-pythons.sh 3.12       # just these
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VERSIONS=("$@")
[ ${#VERSIONS[@]} -gt 0 ] || VERSIONS=(3.11 3.12 3.13)
WORK="$(mktemp -d "${TMPDIR:-/tmp}/gear_rig_pythons.XXXXXX")"
echo "gear_rig_sim: testing $(git -C "$ROOT" rev-parse --short HEAD) under Python ${VERSIONS[*]}; logs in $WORK"
status=0
find_python() {  # $1 = 3.X -> a working interpreter's path, or nothing
  local v="$1" candidate root
  if command -v "python$v" >/dev/null 2>&1 && "python$v" -c '' >/dev/null 2>&1; then
    command -v "python$v"
    return
  fi
  root="$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")"
  for candidate in "$root"/versions/"$v".*/bin/"python$v"; do
    if [ -x "$candidate" ] && "$candidate" -c '' >/dev/null 2>&1; then
      echo "$candidate"
      return
    fi
  done
}
for v in "${VERSIONS[@]}"; do
  py="$(find_python "$v")"
  if [ -z "$py" ] || ! full="$("$py" -c 'import platform; print(platform.python_version())' 2>/dev/null)"; then
    echo "python $v: not found on this machine"
    status=1
    continue
  fi
  dir="$WORK/py$v"
  mkdir -p "$dir"
  git clone -q "$ROOT" "$dir/main"
  [ -d "$ROOT/../shared" ] && cp -r "$ROOT/../shared" "$dir/shared"
  log="$dir/test.log"
  start=$(date +%s)
  (cd "$dir/main" && PYTHON="$py" bash scripts/test.sh -q -p no:cacheprovider) >"$log" 2>&1
  rc=$?
  took=$(( $(date +%s) - start ))
  summary="$(grep -E '^[0-9]+ (passed|failed)|^=+ .*(passed|failed).* =+$' "$log" | tail -1 | tr -d '=' | xargs)"
  if [ $rc -eq 0 ]; then
    echo "python $full: ${summary:-passed} (set-up and tests ${took} s)"
  else
    echo "python $full: FAILED (exit $rc) ${summary} (${took} s; see $log)"
    status=1
  fi
done
exit $status
