#!/usr/bin/env bash
# Set up the pinned environment (uv.lock) and run the main job or the test suite. Idempotent.
#   ./run.sh demo [args]   scripted demos -> dataset -> train -> eval -> report   (lerobot-index demo)
#   ./run.sh test [args]   the whole test suite, slow end-to-end tests included (pytest, in parallel)
set -euo pipefail
cd "$(dirname "$0")"
ROBOSUITE_VERSION=1.5.2

find_python312() {
  local candidates=()
  command -v pyenv >/dev/null 2>&1 && candidates+=("$(pyenv root)"/versions/3.12*/bin/python)
  candidates+=("$HOME"/.pyenv/versions/3.12*/bin/python python3.12)
  for py in "${candidates[@]}"; do
    if command -v "$py" >/dev/null 2>&1 && "$py" -c 'import sys; assert sys.version_info[:2] == (3, 12)' 2>/dev/null; then
      command -v "$py"; return 0
    fi
  done
  echo "error: Python 3.12 not found (LeRobot 0.7 needs it); install it, e.g. 'pyenv install 3.12'" >&2
  return 1
}

setup() {
  if ! command -v uv >/dev/null 2>&1; then
    echo "installing uv (the project's installer) with pip ..." >&2
    python3 -m pip install --quiet --user uv 2>/dev/null || python3 -m pip install --quiet uv
    export PATH="$HOME/.local/bin:$PATH"
    hash -r
  fi
  local py
  py=$(find_python312)
  # --frozen: install exactly uv.lock, never re-resolve. robosuite goes in without its requirements, as
  # the README tells pip users: [sim] carries them all but mink, whose numpy<2 pin clashes with LeRobot's.
  uv sync --frozen --extra sim --extra dev --python "$py" --quiet
  uv pip install --python .venv/bin/python --no-deps --quiet "robosuite==$ROBOSUITE_VERSION"
}

export HF_HUB_OFFLINE="${HF_HUB_OFFLINE:-1}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export TOKENIZERS_PARALLELISM=false

cmd="${1:-}"
shift || true
case "$cmd" in
  demo)
    setup
    exec .venv/bin/lerobot-index demo "$@"
    ;;
  test)
    setup
    # One worker per core (at most 4), whole test files per worker so each file's fixtures are built once.
    # PYTEST_WORKERS=0 runs everything in this one process (e.g. for pdb).
    exec .venv/bin/python -m pytest -n "${PYTEST_WORKERS:-auto}" --maxprocesses=4 --dist loadfile "$@"
    ;;
  setup)
    setup
    ;;
  *)
    echo "usage: ./run.sh {demo|test|setup} [args]" >&2
    exit 2
    ;;
esac
