"""A command run as a user runs it, for the Ctrl-C and output-folder tests: its own session, its stderr read as it comes, Ctrl-C sent to its whole process group."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

__all__ = ["Command", "session_processes", "ROOT"]

ROOT = Path(__file__).resolve().parents[2]


def session_processes(sid: int) -> list[str]:
    """Processes still in session ``sid``: the command's own, Dask's workers included."""
    out = subprocess.run(["ps", "-eo", "pid,sid,args"], capture_output=True, text=True).stdout
    return [line for line in out.splitlines()[1:]  # a zombie has ended already
            if line.split(None, 2)[1:2] == [str(sid)] and "<defunct>" not in line]


class Command:
    """``scara-cosim ARGS`` in a session of its own (as a terminal's foreground job)."""

    def __init__(self, *args: str) -> None:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen([sys.executable, "-m", "scara_cosim.app.cli", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, start_new_session=True, env=env, cwd=ROOT)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)

    @property
    def stderr(self) -> str:
        return "".join(self.lines)

    def wait_for(self, text: str, timeout: float = 120) -> None:
        """Return once ``text`` is on stderr; fail if the command ends or time runs out."""
        end = time.monotonic() + timeout
        while text not in self.stderr:
            assert self.proc.poll() is None, f"ended before {text!r}: {self.stderr}"
            assert time.monotonic() < end, f"no {text!r} in {timeout} s: {self.stderr}"
            time.sleep(0.05)

    def ctrl_c(self) -> None:
        """SIGINT to the whole process group, as Ctrl-C in a terminal sends it."""
        os.killpg(self.proc.pid, signal.SIGINT)

    def kill(self) -> None:
        """SIGKILL to the whole process group (a killed job)."""
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(30)

    def finish(self, timeout: float = 120) -> int:
        """The exit code, once the command and every process of its session have ended."""
        code = self.proc.wait(timeout)
        self._reader.join(10)
        end = time.monotonic() + 15  # a cluster's last workers end just after the client
        while session_processes(self.proc.pid) and time.monotonic() < end:
            time.sleep(0.1)
        return code
