"""Runs Windows test programs under Wine, in a Wine prefix of the project's own in the user's cache."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

__all__ = [
    "WineError", "default_prefix", "wine_loader", "prepare_prefix", "run_windows", "windows_path",
]

# Debian's wine64 package puts its loader outside PATH; other installs name it wine64 or wine.
_LOADERS = ("wine64", "/usr/lib/wine/wine64", "wine")
PREFIX_TIMEOUT = 300.0


def default_prefix() -> Path:
    """``$XDG_CACHE_HOME/scara-cosim/wine`` (``~/.cache/...`` by default).

    Never inside the repository: a prefix's drive Z: is a link to ``/``, and setuptools'
    package discovery follows links, so ``pip install -e .`` would walk the file system
    through it without end.
    """
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "scara-cosim" / "wine"


class WineError(RuntimeError):
    """Wine is missing, or its prefix could not be created."""


def wine_loader() -> str | None:
    """Return the Wine loader to run 64-bit programs with, or None when Wine is not installed."""
    for name in _LOADERS:
        found = shutil.which(name)
        if found:
            return found
    return None


def _wineserver(loader: str) -> str:
    for candidate in ("wineserver", str(Path(loader).parent / "wineserver")):
        found = shutil.which(candidate)
        if found:
            return found
    raise WineError(f"no wineserver next to {loader}")


def _environment(prefix: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        WINEPREFIX=str(prefix), WINEARCH="win64", WINEDEBUG="-all",
        # no Mono or Gecko: the prefix would otherwise offer to download them
        WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    return env


def _run_to_files(cmd: list[str], env: dict[str, str], timeout: float):
    # Wine's helper processes (services.exe, winedevice.exe) inherit the standard streams and
    # outlive the program by seconds; pipes would make every run wait for them, files do not.
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=err, env=env,
                              timeout=timeout)
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(cmd, proc.returncode, out.read(), err.read())


@functools.lru_cache(maxsize=None)
def prepare_prefix(prefix: Path | None = None) -> tuple[Path, float]:
    """Create the Wine prefix once (wineboot); return it and the seconds that took (0: it existed).

    Parameters
    ----------
    prefix : Path, optional
        Default :func:`default_prefix`.

    Raises
    ------
    WineError
        If no Wine loader is installed or wineboot fails.
    """
    loader = wine_loader()
    if loader is None:
        raise WineError("no Wine loader (wine64) installed")
    prefix = Path(prefix or default_prefix())
    if (prefix / "system.reg").exists():
        return prefix, 0.0
    prefix.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    env = _environment(prefix)
    proc = _run_to_files([loader, "wineboot", "--init"], env, PREFIX_TIMEOUT)
    # the server writes the registry (system.reg) only when it shuts down: wait for that
    subprocess.run([_wineserver(loader), "--wait"], env=env, timeout=PREFIX_TIMEOUT,
                   stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if proc.returncode != 0 or not (prefix / "system.reg").exists():
        raise WineError(f"wineboot --init in {prefix} failed ({proc.returncode}):\n"
                        f"{proc.stderr[-2000:]}")
    return prefix, time.perf_counter() - start


def windows_path(path: str | Path) -> str:
    """Return ``path`` as Wine's Windows programs see it (drive Z: is the Unix root)."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


def run_windows(exe: str | Path, args: list[str], timeout: float = 120.0):
    """Run the Windows program ``exe`` with ``args`` under Wine in the project's prefix.

    Returns
    -------
    subprocess.CompletedProcess
        With ``stdout`` and ``stderr`` as text.
    """
    prefix, _ = prepare_prefix()
    return _run_to_files([wine_loader(), str(exe), *args], _environment(prefix), timeout)
