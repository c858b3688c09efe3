"""The layer contract kept by import-linter: ``lint-imports`` over the tree as it is installed.

grimp, import-linter's graph, finds a package's modules by walking its folder, and the
folder ``analysis/`` is installed as ``scara_cosim.analysis`` (setup.py's package_dir), so
a walk of ``scara_cosim/`` alone does not see it. This tool lays a view of the installed
tree in a temporary folder (``scara_cosim/`` with ``analysis/`` inside, made of links to
the files, nothing copied), puts it first on the import path and runs ``lint-imports``
with the contracts of pyproject.toml's ``[tool.importlinter]``.

Run ``python tools/lint_imports.py [ROOT]``; it exits as ``lint-imports`` does (0 kept,
1 broken).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["ROOT", "installed_view", "lint_imports", "main"]

ROOT = Path(__file__).resolve().parents[1]
#: Folder of the checkout -> where the installed package holds it (setup.py's package_dir).
INSTALLED_AT = {"scara_cosim": Path("scara_cosim"), "analysis": Path("scara_cosim", "analysis")}


def installed_view(root: Path, into: Path) -> Path:
    """Lay the tree of ``root`` in ``into`` as it is installed (links to its files)."""
    # a link scara_cosim/analysis already in the tree (a recipe's copy has one) is skipped:
    # the folder analysis/ is laid there itself
    nested = {p for p in INSTALLED_AT.values() if p.parts[1:]}
    for folder, place in INSTALLED_AT.items():
        top = (root / folder).resolve()

        def ignore(path: str, names: list[str], top: Path = top, folder: str = folder
                   ) -> list[str]:
            inner = [n for n in names if Path(path) == top and Path(folder, n) in nested]
            return [n for n in names if n == "__pycache__"] + inner

        shutil.copytree(top, into / place, copy_function=os.symlink, ignore=ignore)
    return into


def lint_imports(root: Path = ROOT) -> subprocess.CompletedProcess:
    """``lint-imports`` over the installed view of ``root`` with ``root``'s contracts."""
    with tempfile.TemporaryDirectory(prefix="lint-imports-") as tmp:
        view = installed_view(root, Path(tmp))
        env = {**os.environ, "PYTHONPATH": str(view)}
        # lint-imports' own entry point, through this interpreter (no script on PATH needed)
        command = [sys.executable, "-c", "import sys; from importlinter.cli import "
                   "lint_imports_command as main; sys.argv[0] = 'lint-imports'; sys.exit(main())"]
        # run from the view: the checkout itself must not shadow it on the import path
        return subprocess.run([*command, str(root / "pyproject.toml"), "--no-cache",
                               "--no-logo"], cwd=view, env=env, capture_output=True,
                              text=True, timeout=300)


def main(argv: list[str] | None = None) -> int:
    """Run the contracts; print what lint-imports prints; return its exit code."""
    args = sys.argv[1:] if argv is None else argv
    done = lint_imports(Path(args[0]) if args else ROOT)
    sys.stdout.write(done.stdout)
    sys.stderr.write(done.stderr)
    return done.returncode


if __name__ == "__main__":
    raise SystemExit(main())
