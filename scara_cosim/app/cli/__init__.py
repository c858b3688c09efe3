"""The command line: one parser for every command, its checks and its one-line answers (``scara-cosim``, ``python -m scara_cosim.app.cli``)."""

from scara_cosim.app.cli.program import build_parser, main

__all__ = ["build_parser", "main"]
