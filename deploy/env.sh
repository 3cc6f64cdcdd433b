# Sourced by deploy/main and deploy/test: create or reuse .venv and install the project with all its extras
# into it (again only when pyproject.toml changed).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
  "$VENV/bin/pip" install -q --upgrade pip
fi
STAMP="$VENV/.rclaser-installed"
if [ ! -f "$STAMP" ] || ! cmp -s "$ROOT/pyproject.toml" "$STAMP"; then
  echo "installing rclaser into $VENV ..." >&2
  # every extra (oakd, serial, viewer, calibration, recording, secure: pyproject.toml) and the tests' packages
  if ! "$VENV/bin/pip" install -e "$ROOT[all,dev]" > "$VENV/install.log" 2>&1; then
    cat "$VENV/install.log" >&2
    exit 1
  fi
  cp "$ROOT/pyproject.toml" "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
