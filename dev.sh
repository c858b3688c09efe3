#!/usr/bin/env bash
# Sets up the project from the repository alone (virtual environment, built FMU), then runs a job.
#   ./dev.sh test                 run the test suite
#   ./dev.sh reproduce --out DIR  rerun the paper's study and write the report
#   ./dev.sh build-fmu            only build the FMUs (build/ScaraSR800.fmu, ScaraSR800_fmi3.fmu)
#   ./dev.sh bench                run the benchmark scripts
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"
venv="$here/.venv"
py="$venv/bin/python"

# System packages, Debian names: the win64 binaries (MinGW-w64 cross compiler) and their
# test (Wine), valgrind for the FMU's memory test, and chromium for the report's browser
# test (Playwright drives it; no `playwright install` download). Without them the FMU is
# built with linux64 binaries only, and the win64, valgrind or browser tests skip.
missing=()
notes=()  # what the one line says besides the venv and the FMUs
command -v x86_64-w64-mingw32-gcc >/dev/null || missing+=(gcc-mingw-w64-x86-64)
command -v wine64 >/dev/null || [ -x /usr/lib/wine/wine64 ] || missing+=(wine64)
command -v valgrind >/dev/null || missing+=(valgrind)
command -v chromium >/dev/null || missing+=(chromium)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "dev.sh: installing ${missing[*]} (cross compiler, Wine, valgrind, chromium)" >&2
    log="$(mktemp)"
    if ! { apt-get update -qq &&
           DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
             "${missing[@]}"; } >"$log" 2>&1; then
      cat "$log" >&2
      echo "dev.sh: installing ${missing[*]} failed: the tests that need them are skipped" >&2
    fi
    rm -f "$log"
  else
    # said in dev.sh's one line below
    notes+=("not installed: ${missing[*]} (needs root and apt-get; their tests skip)")
  fi
fi

# libcosimpy (the test extra's second importer) has wheels for Linux x86_64 and Windows only;
# setuptools' own bdist_wheel (the build extra) lets tests/test_installed_package.py build the wheel
deps_check='import platform, scara_cosim, fmpy, control, pytest, xdist, hypothesis, distributed, pyarrow, pandas, numba, filelock, lazy_loader, PIL, imageio_ffmpeg, rich
import playwright, setuptools.command.bdist_wheel, ruff, importlinter, jedi, mypy, nbclient, nbformat, ipykernel
if (platform.system(), platform.machine()) in {("Linux", "x86_64"), ("Windows", "AMD64")}:
    import libcosimpy'
# Each step's output (pip's editable-install notice, CMake's, the FMU paths) goes to a log,
# shown only when the step fails; what was done is one line on stderr.
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
quietly() {
  if ! "$@" >>"$log" 2>&1; then
    cat "$log" >&2
    echo "dev.sh: failed: $*" >&2
    exit 1
  fi
}
venv_done="venv ready"
if [ ! -x "$py" ] || ! "$py" -c "$deps_check" 2>/dev/null; then
  echo "dev.sh: creating the virtual environment in .venv (a few minutes)" >&2
  quietly python3 -m venv "$venv"
  quietly "$py" -m pip install --quiet --upgrade pip
  quietly "$py" -m pip install --quiet -e ".[test,build]"
  venv_done="venv created"
fi

job="${1:-test}"
shift || true
quietly "$py" -m scara_cosim.fmi.build --quiet
grep -q "has Linux binaries only" "$log" && notes+=("FMUs without win64 binaries (no MinGW-w64)")
echo "dev.sh: $venv_done, FMUs built (build/ScaraSR800.fmu, build/ScaraSR800_fmi3.fmu)$(
  printf '; %s' "${notes[@]+"${notes[@]}"}" | sed 's/^; $//')" >&2
rm -f "$log"  # before exec, which leaves the EXIT trap behind
case "$job" in
  # two processes (pytest-xdist): many tests run a single-threaded loop, so the suite would
  # leave a second core idle; tests sharing a session fixture keep to one process
  test) exec "$py" -m pytest --numprocesses 2 --dist loadgroup "$@" ;;
  reproduce) exec "$py" -m scara_cosim.app.cli reproduce "$@" ;;
  build-fmu) exit 0 ;;
  bench) for b in benchmarks/*.py; do "$py" "$b" "$@"; done ;;
  *) echo "dev.sh: unknown job '$job' (use test, reproduce, build-fmu or bench)" >&2; exit 2 ;;
esac
