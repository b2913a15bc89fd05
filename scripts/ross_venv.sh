#!/usr/bin/env bash
# Make (or refresh) the virtual environment of ROSS (ross-rotordynamics 2.3.0, its potential-
# energy gear mesh, ross/gear_element.py) in .venv-ross from a Python 3.13 interpreter
# (ROSS_PYTHON=... picks another), apart from the project's .venv, and print its python.
# test/test_ross_tvms.py runs ROSS through it in a subprocess (scripts/ross_tvms.py).
# The versions are pinned (scripts/ross_constraints.txt).
# plotly < 6: ROSS 2.3.0's plot theme names plotly 5's scattermapbox, which plotly 6 dropped.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${GEAR_RIG_ROSS_VENV:-$ROOT/.venv-ross}"
# The interpreter: ROSS_PYTHON, else python3.13 on PATH, else pyenv's 3.13.
PY="${ROSS_PYTHON:-}"
if [ -z "$PY" ]; then
  for candidate in python3.13 "$(pyenv root 2>/dev/null)"/versions/3.13*/bin/python; do
    if "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 13))' 2>/dev/null; then
      PY="$candidate"
      break
    fi
  done
fi
if [ -z "$PY" ]; then  # ROSS 2.3.0 asks for Python >= 3.9: this one, then
  PY="$(command -v python3)"
  echo "gear_rig_sim: no Python 3.13 for ROSS's environment; trying $("$PY" -V 2>&1) (ROSS_PYTHON picks another)" >&2
fi
STAMP="$VENV/.installed"
WANT="$(cat "$ROOT/scripts/ross_venv.sh" "$ROOT/scripts/ross_constraints.txt" | sha256sum | cut -c1-16)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  echo "gear_rig_sim: preparing ROSS's virtual environment in $VENV ..." >&2
  "$PY" -m venv "$VENV"
  # --no-compile: ROSS runs once a suite, and compiling the ~20,000 files it installs (plotly's
  # among them) up front cost more than compiling what it imports when it runs (93 -> 36 s here)
  "$VENV/bin/python" -m pip install -q --no-compile -c "$ROOT/scripts/ross_constraints.txt" "ross-rotordynamics==2.3.0" "plotly>=5,<6" 2>&1 \
    | { grep -v "^WARNING: Location '.*' is ignored" || true; } >&2
  echo "$WANT" > "$STAMP"
fi
echo "$VENV/bin/python"
