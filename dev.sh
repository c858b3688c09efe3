#!/usr/bin/env bash
# Sets up the project from the repository alone (virtual environment, built FMU), then runs a job.
#   ./dev.sh test                 run the test suite
#   ./dev.sh reproduce --out DIR  rerun the paper's study and write the report
#   ./dev.sh build-fmu            only build build/ScaraSR800.fmu
#   ./dev.sh bench                run the benchmark scripts
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
venv="$here/.venv"
py="$venv/bin/python"

if [ ! -x "$py" ] || ! "$py" -c "import scara_cosim, fmpy, control, pytest, distributed, pyarrow, pandas" 2>/dev/null; then
  echo "dev.sh: creating the virtual environment in .venv" >&2
  python3 -m venv "$venv"
  "$py" -m pip install --quiet --upgrade pip
  "$py" -m pip install --quiet -e ".[test,build]"
fi

job="${1:-test}"
shift || true
"$py" -m scara_cosim.fmi.build --quiet
case "$job" in
  test) exec "$py" -m pytest "$@" ;;
  reproduce) exec "$py" -m scara_cosim.app.cli reproduce "$@" ;;
  build-fmu) exit 0 ;;
  bench) for b in benchmarks/*.py; do "$py" "$b" "$@"; done ;;
  *) echo "dev.sh: unknown job '$job' (use test, reproduce, build-fmu or bench)" >&2; exit 2 ;;
esac
