"""Signals of one co-simulation run at the communication points, and their CSV export."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from scara_cosim.model import COLUMNS, INPUT_NAMES, OUTPUT_NAMES
from scara_cosim.model.trajectory import Q1D, Q1D_DOT, Q2D, Q2D_DOT, XD, YD

from .result_file import write_atomic

__all__ = ["ERROR_COLUMNS", "LOGGED_PREFIX", "SignalLog"]

#: ex = xd - x, ey = yd - y, e_i = q_id - q_i, ed_i = q_id_dot - qd_i.
ERROR_COLUMNS = ("ex", "ey", "e1", "e2", "ed1", "ed2")
#: The column of a controller FMU's variable that a run logs is this and its name
#: (``controller.e1``): its own names may be the log's (``e1``, ``tau1``).
LOGGED_PREFIX = "controller."


@dataclasses.dataclass(frozen=True)
class SignalLog:
    """Sampled signals of a run; row k belongs to t_k = k dt.

    Build it with :meth:`from_arrays`, which derives the errors.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Communication points in s.
    reference : ndarray, shape (N, 12)
        Reference rows, columns as :data:`scara_cosim.model.trajectory.COLUMNS`.
    outputs : ndarray, shape (N, 6)
        Plant outputs, columns as :data:`OUTPUT_NAMES`.
    torque : ndarray, shape (N, 2)
        Torque computed at t_k and held over [t_k, t_k+1), in N.m.
    errors : ndarray, shape (N, 6)
        Tracking errors, columns as :data:`ERROR_COLUMNS`.
    logged_names : tuple of str
        The controller FMU's variables the run logged (none by default).
    logged : ndarray, shape (N, len(logged_names))
        Their values at t_k, read after its inputs were set (as its torques); columns
        ``controller.<name>`` (:data:`LOGGED_PREFIX`).
    """

    t: np.ndarray
    reference: np.ndarray
    outputs: np.ndarray
    torque: np.ndarray
    errors: np.ndarray
    logged_names: tuple[str, ...] = ()
    logged: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.logged is None:
            object.__setattr__(self, "logged", np.zeros((self.t.shape[0], 0)))

    @classmethod
    def empty(cls) -> "SignalLog":
        """A log with no sample (a run that logged nothing)."""
        return cls.from_arrays(np.zeros(0), np.zeros((0, len(COLUMNS))),
                               np.zeros((0, len(OUTPUT_NAMES))), np.zeros((0, len(INPUT_NAMES))))

    @classmethod
    def from_arrays(cls, t: np.ndarray, reference: np.ndarray, outputs: np.ndarray,
                    torque: np.ndarray, logged_names: tuple[str, ...] = (),
                    logged: np.ndarray | None = None) -> "SignalLog":
        """Assemble a log and compute its errors.

        Parameters
        ----------
        t : array_like, shape (N,)
        reference : array_like, shape (N, 12)
        outputs : array_like, shape (N, 6)
        torque : array_like, shape (N, 2)
        logged_names : tuple of str, optional
            A controller FMU's variables logged by the run.
        logged : array_like, shape (N, len(logged_names)), optional
            Their values.

        Raises
        ------
        ValueError
            If the lengths or widths do not match.
        """
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        shapes = {"reference": (np.shape(reference), (n, len(COLUMNS))),
                  "outputs": (np.shape(outputs), (n, len(OUTPUT_NAMES))),
                  "torque": (np.shape(torque), (n, len(INPUT_NAMES))),
                  "logged": (np.shape(logged) if logged is not None else (n, 0),
                             (n, len(logged_names)))}
        for name, (got, want) in shapes.items():
            if got != want:
                raise ValueError(f"{name} has shape {got}, expected {want}")
        ref, out = np.asarray(reference, float), np.asarray(outputs, float)
        errors = np.column_stack((
            ref[:, XD] - out[:, 4], ref[:, YD] - out[:, 5],
            ref[:, Q1D] - out[:, 0], ref[:, Q2D] - out[:, 1],
            ref[:, Q1D_DOT] - out[:, 2], ref[:, Q2D_DOT] - out[:, 3],
        ))
        return cls(t=t, reference=ref, outputs=out, torque=np.asarray(torque, float),
                   errors=errors, logged_names=tuple(logged_names),
                   logged=None if logged is None else np.asarray(logged, float))

    def __len__(self) -> int:
        return self.t.shape[0]

    def column(self, name: str) -> np.ndarray:
        """Any column by its CSV name ("time", "xd", "q1", "tau1", "ex", ...).

        Raises
        ------
        KeyError
            If there is no such column.
        """
        if name == "time":
            return self.t
        for names, table in ((COLUMNS, self.reference), (OUTPUT_NAMES, self.outputs),
                             (INPUT_NAMES, self.torque), (ERROR_COLUMNS, self.errors)):
            if name in names:
                return table[:, names.index(name)]
        own = name.removeprefix(LOGGED_PREFIX)
        if name.startswith(LOGGED_PREFIX) and own in self.logged_names:
            return self.logged[:, self.logged_names.index(own)]
        raise KeyError(f"no signal {name!r}; columns are {self.header()}")

    @property
    def ex(self) -> np.ndarray:
        """xd - x in m."""
        return self.errors[:, 0]

    @property
    def ey(self) -> np.ndarray:
        """yd - y in m."""
        return self.errors[:, 1]

    @property
    def error_norm(self) -> np.ndarray:
        """Euclidean tracking error sqrt(ex^2 + ey^2) in m."""
        return np.hypot(self.errors[:, 0], self.errors[:, 1])

    def head(self, n: int) -> "SignalLog":
        """The first ``n`` samples (views, no copy)."""
        return SignalLog(self.t[:n], self.reference[:n], self.outputs[:n], self.torque[:n],
                         self.errors[:n], self.logged_names, self.logged[:n])

    @staticmethod
    def column_names() -> tuple[str, ...]:
        """The columns of every log: time first, then references, outputs, torques and
        errors."""
        return ("time",) + COLUMNS + OUTPUT_NAMES + INPUT_NAMES + ERROR_COLUMNS

    def header(self) -> tuple[str, ...]:
        """This log's CSV header: :meth:`column_names`, then ``controller.<name>`` of each
        logged variable of a controller FMU."""
        return self.column_names() + tuple(LOGGED_PREFIX + n for n in self.logged_names)

    def to_csv(self, path: str | Path, every: int = 1) -> Path:
        """Write the log as CSV with a header row, readable by ``fmpy.util.read_csv``.

        Parameters
        ----------
        path : str or Path
            Destination file (:func:`~scara_cosim.sim.result_file.write_atomic`: missing
            folders are created).
        every : int
            Keep every ``every``-th sample, to make long runs' files smaller.

        Returns
        -------
        Path
        """
        if every < 1:
            raise ValueError(f"every={every!r} must be >= 1")
        table = np.column_stack((self.t, self.reference, self.outputs, self.torque,
                                 self.errors, self.logged))[::every]
        # written the atomic way of the JSON results: complete or absent, a pipe or device
        # written through, never replaced
        return write_atomic(path, lambda f: np.savetxt(
            f, table, delimiter=",", header=",".join(self.header()), comments="",
            fmt="%.17g"))
