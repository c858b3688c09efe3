"""The argparse types of the commands' assignments: gains, plant parameters, controller lists."""

from __future__ import annotations

import argparse
import re

__all__ = ["gain", "assignment", "keyed_gain", "controller_keys"]


def gain(text: str) -> tuple[str, object]:
    """An argparse type: ``NAME=VALUE`` with one number, a pair ``a,b`` or a word
    (``true``, an enumeration item of a controller FMU) (``run --gain``)."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--gain {text!r} must look like NAME=VALUE")
    return name, _gain_value(text, value)


# A word, not a number: a controller FMU's Boolean (true, false) or enumeration item,
# which the FMU's parameter checks (a law refuses it as not a number).
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")


def _gain_value(text: str, value: str, words: bool = True) -> object:
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        if words and _WORD.fullmatch(value.strip()):
            return value.strip()
        takes = ("a number, a pair 'a,b' or a word (a controller FMU's true, false or "
                 "enumeration item)") if words else "a number or a pair 'a,b'"
        raise argparse.ArgumentTypeError(f"--gain {text!r}: {value!r} is not {takes}") from None
    if len(parts) not in (1, 2):
        raise argparse.ArgumentTypeError(f"--gain {text!r}: give one value or two (a,b)")
    return parts[0] if len(parts) == 1 else tuple(parts)


def assignment(flag: str):
    """An argparse type of ``flag``: ``NAME=NUMBER`` (``run --plant``)."""
    def parse(text: str) -> tuple[str, float]:
        name, sep, value = text.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = None
        if not sep or not name or number is None:
            raise argparse.ArgumentTypeError(f"{flag} {text!r} must look like NAME=NUMBER")
        return name.strip(), number
    return parse


def keyed_gain(text: str) -> tuple[str, str, object]:
    """An argparse type: ``KEY:NAME=VALUE``, one controller's gain in a study."""
    # The key may be an import path with its own ':' (mypkg.laws:MyLaw:kp=60): the gain
    # name is what follows the last ':' before the '='.
    head, eq, value = text.partition("=")
    key, sep, name = head.rpartition(":")
    if not (sep and key and name and eq):
        raise argparse.ArgumentTypeError(f"--gain {text!r} must look like KEY:NAME=VALUE, "
                                         "e.g. pd:kp=60, smcd:lp=14.2 or mypkg.laws:MyLaw:kp=60")
    # a word only for a controller FMU's key: a law's gains are numbers
    return key, name, _gain_value(text, value, words=key.lower().endswith(".fmu"))


def controller_keys(text: str) -> list[str]:
    """An argparse type: the comma-separated controllers of ``--controllers``."""
    keys = [k.strip() for k in text.split(",") if k.strip()]
    if not keys:
        raise argparse.ArgumentTypeError(f"--controllers {text!r} names no controller")
    return keys
