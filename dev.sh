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

# libcosimpy (the test extra's second importer) has wheels for Linux x86_64 and Windows only
deps_check='import platform, scara_cosim, fmpy, control, pytest
if (platform.system(), platform.machine()) in {("Linux", "x86_64"), ("Windows", "AMD64")}:
    import libcosimpy'
if [ ! -x "$py" ] || ! "$py" -c "$deps_check" 2>/dev/null; then
  echo "dev.sh: creating the virtual environment in .venv" >&2
  python3 -m venv "$venv"
  "$py" -m pip install --quiet --upgrade pip
  "$py" -m pip install --quiet -e ".[test,build]"
fi

job="${1:-test}"
shift || true
# The memory test runs the FMU under valgrind; CI machines are Debian and run this as root.
if [ "$job" = test ] && ! command -v valgrind >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "dev.sh: installing valgrind from Debian" >&2
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq valgrind; } \
      >/dev/null || echo "dev.sh: could not install valgrind; its test will be skipped" >&2
  else
    echo "dev.sh: valgrind is missing and cannot be installed here (needs root and apt-get);" \
         "its test will be skipped" >&2
  fi
fi
"$py" -m scara_cosim.build_fmu --quiet
case "$job" in
  test) exec "$py" -m pytest "$@" ;;
  reproduce) exec "$venv/bin/scara-cosim" reproduce "$@" ;;
  build-fmu) exit 0 ;;
  bench) for b in benchmarks/*.py; do "$py" "$b" "$@"; done ;;
  *) echo "dev.sh: unknown job '$job' (use test, reproduce, build-fmu or bench)" >&2; exit 2 ;;
esac
