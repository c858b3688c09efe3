"""One rule for an output folder: one writer at a time (the second refused at once with the holder's PID), an earlier result refused unless --resume or --force."""

import json
import time

from support.interrupts import Command
from test_cli_interrupts import SPEC


def _one_line(command: Command, code: int) -> str:
    assert command.finish() == code, command.stderr
    lines = command.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in lines[0], command.stderr
    return lines[0]


def test_a_second_writer_is_refused_at_once_and_a_killed_one_blocks_nothing(tmp_path):
    spec, out = tmp_path / "spec.toml", tmp_path / "s"
    spec.write_text(SPEC)
    args = ("sweep", "run", str(spec), "--out", str(out), "--workers", "1", "--chunk-size", "1")
    first = Command(*args)
    first.wait_for("sweep 'interrupt test'")
    start = time.monotonic()
    second = Command(*args, "--quiet")
    line = _one_line(second, 1)
    assert time.monotonic() - start < 30  # at once: it does not wait for the first
    assert line == (f"scara-cosim sweep run: error: {out} is being written by process {first.proc.pid} "
                    "(`scara-cosim sweep run`); wait for it to end or choose another --out")
    first.kill()  # SIGKILL: its lock goes with it
    third = Command(*args, "--quiet", "--resume")
    assert third.finish() == 0, third.stderr
    assert json.loads((out / "sweep.json").read_text())["status"] == "complete"


def test_a_rerun_is_refused_and_force_leaves_nothing_stale(tmp_path):
    out = tmp_path / "e"
    args = ("experiment", "1", "--quick", "--out", str(out), "--workers", "1", "--stepper",
            "python", "--quiet")
    assert Command(*args, "--controllers", "pd,id").finish() == 0
    rerun = Command(*args, "--controllers", "pd")
    line = _one_line(rerun, 2)
    assert line.startswith(f"scara-cosim experiment: error: --out '{out}' holds an earlier result of "
                           "`experiment 1` (arm_animation.html, experiment1_id.csv, experiment1_pd.csv, ...)")
    assert line.endswith("rerun with --resume to continue it or --force to replace it")
    assert sorted(json.loads((out / "table1.json").read_text())) == ["id", "pd"]
    assert Command(*args, "--controllers", "pd", "--force").finish() == 0
    assert sorted(json.loads((out / "table1.json").read_text())) == ["pd"]
    assert not (out / "experiment1_id.csv").exists()  # the earlier run's files are gone
    resumed = Command(*args, "--controllers", "pd", "--resume")
    assert "holds the complete result of `experiment 1`" in _one_line(resumed, 0)


def test_resume_keeps_a_phase_only_while_its_files_are_whole(tmp_path):
    """What reproduce --resume keeps: a finished phase whose files are all whole; a figure
    cut short (a Ctrl-C in the drawing process) or a JSON file gone runs it again."""
    from scara_cosim.app.output_folder import OutputFolder

    png = b"\x89PNG\r\n\x1a\n" + b"\x00" * 20 + b"\x00\x00\x00\x00IEND\xaeB`\x82"
    (tmp_path / "fig.png").write_bytes(png)
    (tmp_path / "a.json").write_text('{"x": 1}')
    first = OutputFolder(tmp_path, "reproduce", {"quick": True}, phases=2).open()
    first.start()
    first.done("one", [tmp_path / "fig.png", tmp_path / "a.json"], {"found": 42})
    first.close()

    def kept():
        folder = OutputFolder(tmp_path, "reproduce", {"quick": True}, resume=True).open()
        try:
            return folder.kept("one")
        finally:
            folder.close()

    assert kept() == {"found": 42}
    (tmp_path / "fig.png").write_bytes(png[:-8])
    assert kept() is None
    (tmp_path / "fig.png").write_bytes(png)
    (tmp_path / "a.json").unlink()
    assert kept() is None
