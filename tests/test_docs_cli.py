"""docs/cli.md's options, choices and examples are build_parser()'s (a planted mismatch fails)."""

from pathlib import Path

import pytest

from support.docs_check import check_cli_doc, check_cli_examples, parser_commands
from scara_cosim.app.cli import build_parser

CLI = Path(__file__).resolve().parent.parent / "docs" / "cli.md"


@pytest.fixture(scope="module")
def page():
    return CLI.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def parser():
    return build_parser()


def _planted(page, old, new):
    assert page.count(old) == 1, f"docs/cli.md no longer has {old!r} once"
    return page.replace(old, new)


def test_parser_walk_finds_every_sub_command(parser):
    assert sorted(parser_commands(parser)) == sorted(
        ["run", "experiment", "robustness", "analyse", "reproduce", "sweep run", "tune", "forensics",
         "fmu-path", "export controller", "export ssp", "compare", "animate"])


def test_cli_doc_options_are_the_parsers(page, parser):
    """Each command's options in docs/cli.md (its usage, its table, the shared table) are
    exactly the parser's, with the same choices."""
    assert check_cli_doc(page, parser) == []


def test_cli_doc_examples_parse(page, parser):
    assert check_cli_examples(page, parser) == []


@pytest.mark.parametrize("old, new, expected", [
    # an option removed from a command's usage and table
    ("                          [--docs FILE] [--workers N]", "                          [--workers N]",
     None),
    # a bogus option added to a command's table
    ("| `--quiet` | print nothing |", "| `--quiet` | print nothing |\n| `--bogus X` | nothing |",
     ["scara-cosim analyse: docs/cli.md documents --bogus, which the parser does not have"]),
    # a bogus option in a usage block
    ("[--resume] [--quick]", "[--resume] [--fast] [--quick]",
     ["scara-cosim sweep run: docs/cli.md documents --fast, which the parser does not have"]),
    # a shared row renamed: every command it names loses --stepper (run keeps its own row)
    ("| `--stepper auto\\|compiled\\|python` | the master's step engine, who makes the steps "
     "(also on `run`)",
     "| `--loopy` | the master's step engine, who makes the steps (also on `run`)",
     [f"scara-cosim {c}: {m}" for c in ("experiment", "robustness", "reproduce", "sweep run",
                                        "forensics")
      for m in ("--stepper is an option of the parser that docs/cli.md does not document",
                "docs/cli.md documents --loopy, which the parser does not have")]
     + ["scara-cosim run: docs/cli.md documents --loopy, which the parser does not have"]),
    # choices that are not the parser's
    ("| `--stepper auto\\|compiled\\|python` | who makes the steps, as above |",
     "| `--stepper auto\\|compiled\\|fast` | who makes the steps, as above |",
     ["scara-cosim run: docs/cli.md gives --stepper the choices auto|compiled|fast, the parser "
      "auto|compiled|python"]),
    ("scara-cosim experiment {1,2} --out DIR", "scara-cosim experiment {1,2,3} --out DIR",
     ["scara-cosim experiment: the usage in docs/cli.md gives the choices {1,2,3}, the parser "
      "{1,2}"]),
    ("scara-cosim {run,experiment,robustness,analyse,reproduce,sweep,tune,forensics,fmu-path,"
     "export,compare,animate} ...",
     "scara-cosim {run,experiment,robustness,analyse,reproduce,sweep,tune,forensics,fmu-path,"
     "compare,animate} ...",
     ["scara-cosim: the usage in docs/cli.md gives the choices "
      "{run,experiment,robustness,analyse,reproduce,sweep,tune,forensics,fmu-path,compare,"
      "animate}, the parser {run,experiment,robustness,analyse,reproduce,sweep,tune,forensics,"
      "fmu-path,export,compare,animate}"]),
    # a section lost
    ("## forensics\n", "## Forensics of the paper\n",
     ["scara-cosim forensics: docs/cli.md has no section '## forensics'"]),
    # prose naming an option the command lacks
    ("`--resume` continues a killed sweep", "`--restart` continues a killed sweep",
     ["scara-cosim sweep run: docs/cli.md names --restart, which the parser does not have"]),
])
def test_planted_option_mismatch_is_reported(page, parser, old, new, expected):
    if expected is None:  # --docs removed from reproduce's usage, then from its table too
        wrong = _planted(_planted(page, old, new), "| `--docs FILE` |", "| `--doc FILE` |")
        expected = ["scara-cosim reproduce: --docs is an option of the parser that docs/cli.md "
                    "does not document",
                    "scara-cosim reproduce: docs/cli.md documents --doc, which the parser does "
                    "not have"]
    else:
        wrong = _planted(page, old, new)
    assert sorted(check_cli_doc(wrong, parser)) == sorted(expected)


def test_planted_bad_example_is_reported(page, parser):
    wrong = _planted(page, "scara-cosim forensics --quick --out fx --rows pdg",
                     "scara-cosim forensics --quick --out fx --rows pdg --t-end 3")
    problems = check_cli_examples(wrong, parser)
    assert len(problems) == 1 and "--t-end 3" in problems[0] and "unrecognized" in problems[0]
