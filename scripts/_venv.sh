# Sourced by the scripts in this folder: make (or refresh) the project's virtual environment in
# .venv from nothing but a Python 3.10+ interpreter, then put it first on PATH.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${GEAR_RIG_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3}"
STAMP="$VENV/.installed"
WANT="$(cat "$ROOT/setup.py" "$ROOT/scripts/constraints.txt" | sha256sum | cut -c1-16)"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "$WANT" ]; then
  echo "gear_rig_sim: preparing the virtual environment in $VENV ..." >&2
  "$PY" -m venv "$VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip >&2
  "$VENV/bin/python" -m pip install -q -c "$ROOT/scripts/constraints.txt" -e "$ROOT[dds,viewer,plots,test,dask]" >&2
  echo "$WANT" > "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
# numba's on-disk cache lives beside the sources (__pycache__): a second run starts warm.
