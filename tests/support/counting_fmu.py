"""A copy of the plant FMU whose binary counts its own fmi2DoStep calls: the independent count of the steps a study reports.

:func:`counting_fmu` compiles a small shim library in place of the FMU's binary. Every
fmi2 function of the real binary (renamed beside it) is reached through a one-instruction
jump; fmi2DoStep and fmi2EnterInitializationMode count their calls first. The counts are
written as ``"<doSteps> <initialisations>"`` to the file named by the environment
variable :data:`COUNT_FILE_VARIABLE` whenever an instance is freed and when the process
ends, so a command run as a subprocess leaves them behind. Linux x86-64 only (the jumps
are x86-64 assembly), as the project's own binaries are.
"""

from __future__ import annotations

import subprocess
import tempfile
import zipfile
from pathlib import Path

from .controller_fmus import c_compiler

__all__ = ["COUNT_FILE_VARIABLE", "counting_fmu", "read_counts"]

COUNT_FILE_VARIABLE = "SCARA_TEST_STEP_COUNT"
_BINARY_DIR = "binaries/linux64/"
#: Functions the shim writes in C (the counting ones); every other one is a jump.
_COUNTED = ("fmi2DoStep", "fmi2EnterInitializationMode", "fmi2FreeInstance")

_C_HEAD = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static unsigned long long do_steps, initialisations;
"""

_C_TAIL = r"""
static void save(void)
{
    const char *path = getenv("%(variable)s");
    FILE *f = path != NULL ? fopen(path, "w") : NULL;
    if (f != NULL) {
        fprintf(f, "%%llu %%llu\n", do_steps, initialisations);
        fclose(f);
    }
}

__attribute__((constructor)) static void load(void)
{
    Dl_info self;
    char path[4096];
    void *real;
    dladdr((void *)load, &self);
    snprintf(path, sizeof path, "%%s", self.dli_fname);
    char *slash = strrchr(path, '/');
    snprintf(slash + 1, sizeof path - (size_t)(slash + 1 - path), "%%s", "%(real)s");
    real = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real == NULL) {
        fprintf(stderr, "counting FMU: %%s\n", dlerror());
        abort();
    }
%(lookups)s
}

__attribute__((destructor)) static void unload(void) { save(); }

int fmi2DoStep(void *c, double t, double h, int no_set_prior)
{
    ++do_steps;
    return ((int (*)(void *, double, double, int))real_fmi2DoStep)(c, t, h, no_set_prior);
}

int fmi2EnterInitializationMode(void *c)
{
    ++initialisations;
    return ((int (*)(void *))real_fmi2EnterInitializationMode)(c);
}

void fmi2FreeInstance(void *c)
{
    ((void (*)(void *))real_fmi2FreeInstance)(c);
    save();
}
"""


def _exported(binary: Path) -> list[str]:
    listing = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                             text=True, check=True).stdout
    return sorted(line.split()[-1] for line in listing.splitlines()
                  if line.split()[-1].startswith("fmi2"))


def _shim_source(names: list[str], real: str) -> str:
    pointers = "".join(f'__attribute__((visibility("hidden"))) void *real_{n};\n' for n in names)
    jumps = "".join(f'__asm__(".text\\n.globl {n}\\n.type {n},@function\\n{n}:\\n'
                    f'    jmp *real_{n}(%rip)\\n");\n' for n in names if n not in _COUNTED)
    lookups = "\n".join(f'    real_{n} = dlsym(real, "{n}");' for n in names)
    tail = _C_TAIL % {"variable": COUNT_FILE_VARIABLE, "real": real, "lookups": lookups}
    return _C_HEAD + pointers + jumps + tail


def counting_fmu(fmu: str | Path, folder: str | Path) -> Path:
    """``folder/<name>``: ``fmu`` with its Linux binary wrapped by the counting shim."""
    fmu, folder = Path(fmu), Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / fmu.name
    with zipfile.ZipFile(fmu) as source, tempfile.TemporaryDirectory() as scratch:
        binary = next(n for n in source.namelist()
                      if n.startswith(_BINARY_DIR) and n.endswith(".so"))
        real_name = "counted_" + Path(binary).name
        real = Path(scratch) / real_name
        real.write_bytes(source.read(binary))
        shim_c, shim = Path(scratch) / "shim.c", Path(scratch) / "shim.so"
        shim_c.write_text(_shim_source(_exported(real), real_name), encoding="utf-8")
        subprocess.run([c_compiler(), "-shared", "-fPIC", "-O2", "-o", str(shim), str(shim_c),
                        "-ldl"], check=True, capture_output=True, text=True)
        with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy:
            for info in source.infolist():
                data = shim.read_bytes() if info.filename == binary else source.read(info)
                copy.writestr(info, data)
            copy.write(real, _BINARY_DIR + real_name)
    return target


def read_counts(path: str | Path) -> tuple[int, int]:
    """(doStep calls, initialisations) the counting FMU wrote to ``path``."""
    steps, inits = Path(path).read_text(encoding="utf-8").split()
    return int(steps), int(inits)
