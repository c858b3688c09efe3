"""When the torque computed at t_k reaches the plant: the one vocabulary of master, controller FMUs and results."""

from __future__ import annotations

import enum

__all__ = ["Coupling", "COUPLINGS"]


class Coupling(str, enum.Enum):
    """How the torque computed at t_k reaches the plant.

    A ``str`` enum, so a member is its value wherever a string is read: a result file
    holds ``"direct"`` or ``"one-step delay"``, as before there was a type.

    DIRECT
        On [t_k, t_k+1): the zero-order hold.
    DELAYED
        On [t_k+1, t_k+2), as masters that exchange values after each step apply it;
        0 on the first step. A controller FMU without direct feedthrough is delayed by
        its own model structure.
    """

    DIRECT = "direct"
    DELAYED = "one-step delay"

    def __str__(self) -> str:
        return self.value

    @classmethod
    def parse(cls, value: Coupling | str) -> Coupling:
        """``value`` as a member: a member, its value, or the word a user types
        ("direct", "delayed").

        Raises
        ------
        ValueError
            Naming the value and the accepted words.
        """
        if isinstance(value, cls):
            return value
        found = _WORDS.get(value) if isinstance(value, str) else None
        if found is None:
            raise ValueError(f"coupling={value!r} is not one of {', '.join(COUPLINGS)}")
        return found


#: The words a user types for a coupling (the CLI's ``--coupling``, ``simulate``).
COUPLINGS = ("direct", "delayed")
_WORDS = {"direct": Coupling.DIRECT, "delayed": Coupling.DELAYED,
          Coupling.DELAYED.value: Coupling.DELAYED}
