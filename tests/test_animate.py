"""`scara-cosim animate` as a user runs it: GIF, MP4 and HTML from an experiment's folder, bad input, the drawn arm against the plant's own output."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from scara_cosim.app.cli import main
from scara_cosim.report.animation_html import animation_page
from scara_cosim.report.arm_frames import ArmRun, arm_frames, read_log_csv
from scara_cosim.sim import SignalLog

FPS, DURATION = 5, 2.0  # 10 frames: enough to see motion, cheap to write as GIF and MP4


def _log_file(path, rows=3, motion=False):
    """A signal log as run --csv writes it, every column, ``rows`` samples at 100 Hz; with
    ``motion`` the joints turn (q1 = 0.5 sin t, q2 = 1 + 0.5 cos t) and the torques follow."""
    names = SignalLog.column_names()
    table = np.zeros((rows, len(names)))
    t = np.arange(rows) * 0.01
    table[:, 0] = t
    if motion:
        for name, values in (("q1", 0.5 * np.sin(t)), ("q2", 1 + 0.5 * np.cos(t)),
                             ("tau1", 10 * np.cos(t)), ("tau2", -5 * np.sin(t))):
            table[:, names.index(name)] = values
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="")
    return path


@pytest.fixture
def log_folder(tmp_path):
    """A folder as `experiment 1 --out` leaves it: two runs' 3 s logs (and a third run's,
    which --controllers leaves out)."""
    folder = tmp_path / "exp1"
    folder.mkdir()
    for key in ("pd", "smcd", "id"):
        _log_file(folder / f"experiment1_{key}.csv", rows=301, motion=True)
    return folder


def _animate(out, folder):
    return subprocess.run([sys.executable, "-m", "scara_cosim.app.cli", "animate", str(folder),
                           "--controllers", "pd,smcd", "--fps", str(FPS), "--duration",
                           str(DURATION), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)


def _player_data(page: str) -> dict:
    return json.loads(re.search(r'<script type="application/json">(.*?)</script>', page,
                                re.S).group(1).replace("<\\/", "</"))


@pytest.mark.parametrize("suffix", ["gif", "mp4", "html"])
def test_animate_writes_the_frames_asked_for(log_folder, tmp_path, suffix):
    out = tmp_path / f"arm.{suffix}"
    done = _animate(out, log_folder)
    assert done.returncode == 0, done.stderr
    assert str(out) in done.stdout and "10 frames" in done.stdout
    n = int(FPS * DURATION)
    if suffix == "gif":
        from PIL import Image, ImageChops

        with Image.open(out) as gif:
            assert gif.n_frames == n
            first = gif.convert("RGB")
            gif.seek(n - 1)
            last = gif.convert("RGB")
        assert ImageChops.difference(first, last).getbbox() is not None  # the arm moved
    elif suffix == "mp4":
        import imageio_ffmpeg

        frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(out))
        assert frames == n and seconds == pytest.approx(DURATION, abs=0.3)
    else:
        page = out.read_text(encoding="utf-8")
        data = _player_data(page)
        assert len(data["times"]) == n and len(data["panels"]) == 2
        assert ">PD<" in page and ">SMCD<" in page
        # plays on its own: no other file named, nothing to fetch (the one URL is SVG's name)
        assert not re.search(r'\b(src|href)=|@import', page)
        assert set(re.findall(r'https?://[^\'"]*', page)) == {"http://www.w3.org/2000/svg"}


@pytest.mark.parametrize("argv, named", [
    (["{logs}", "--out", "{tmp}/arm.avi"], "'.avi'"),
    (["{tmp}/empty", "--out", "{tmp}/arm.gif"], "empty' holds no signal log"),
    (["{tmp}/missing.csv", "--out", "{tmp}/arm.gif"], "missing.csv': no such file"),
    (["{tmp}/table1.json", "--out", "{tmp}/arm.gif"], "table1.json' is no signal log"),
    (["{tmp}/broken.csv", "--out", "{tmp}/arm.html"], "broken.csv': no signal log (no column"),
    (["{logs}", "--controllers", "pd,lqr", "--out", "{tmp}/arm.gif"], "'lqr'"),
    (["{logs}", "--fps", "0", "--out", "{tmp}/arm.gif"], "--fps '0'"),
])
def test_bad_input_is_one_line_naming_it(tmp_path, capsys, argv, named):
    logs = tmp_path / "logs"
    logs.mkdir()
    _log_file(logs / "experiment1_pd.csv")
    (tmp_path / "empty").mkdir()
    (tmp_path / "table1.json").write_text("{}")
    (tmp_path / "broken.csv").write_text("a,b\n1,2\n")
    args = [a.format(tmp=tmp_path, logs=logs) for a in argv]
    with pytest.raises(SystemExit) as info:
        main(["animate", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and err[0].startswith("usage: scara-cosim animate"), err
    assert named in err[1], err
    assert not any(tmp_path.glob("arm.*"))


def test_the_drawn_arm_ends_where_the_plant_says_its_tool_is(quick_reproduction):
    """The links drawn from the model's l1, l2 and the logged angles put the tool at the
    x, y the FMU computed itself (its own kinematics, in C) at every frame."""
    path = quick_reproduction / "experiment1_smcd.csv"
    table = np.genfromtxt(path, delimiter=",", names=True)
    run = ArmRun.from_signals("smcd", read_log_csv(path).__getitem__)
    frames = arm_frames([run], fps=10)
    k = np.searchsorted(table["time"], frames.times, side="right") - 1
    plant_tool = np.column_stack((table["x"][k], table["y"][k]))
    assert len(frames.times) == round(10 * table["time"][-1])  # the default: the whole run
    np.testing.assert_allclose(frames.tip(frames.panels[0]), plant_tool, rtol=0, atol=1e-12)
    assert np.ptp(plant_tool[:, 0]) > 0.1  # the tool travelled: the check saw motion


def _run(label, t_end, rate=100.0):
    """A run with q1 = t, q2 = 2 t (analytic), logged at ``rate`` Hz up to ``t_end``."""
    t = np.arange(0.0, t_end + 1e-9, 1.0 / rate)
    columns = {"time": t, "q1": t, "q2": 2 * t, "tau1": np.sin(t), "tau2": np.cos(t),
               "xd": 0 * t, "yd": 0 * t}
    return ArmRun.from_signals(label, columns.__getitem__)


def test_a_run_that_ended_early_holds_its_last_pose():
    frames = arm_frames([_run("long", 10.0), _run("short", 4.0)], fps=2, duration=5.0)
    np.testing.assert_allclose(frames.times, np.linspace(0, 10, 10))
    long, short = frames.panels
    np.testing.assert_allclose(long.q[:, 0], frames.times, atol=0.01)
    after = frames.times > 4.0
    assert short.t_last == pytest.approx(4.0) and after.sum() == 6
    np.testing.assert_allclose(short.q[after], [[4.0, 8.0]] * 6, atol=1e-9)


def test_a_full_length_study_plays_in_a_small_page():
    """The paper's four laws over 130 s logged at 100 Hz, as reproduce keeps them: 400
    frames (20 s at 20 fps), and a page well under 1 MB."""
    frames = arm_frames([_run(name, 130.0) for name in ("PD", "PD+G", "ID", "SMCD")])
    assert len(frames.times) == 400 and frames.fps == 20
    size = len(animation_page(frames, "t", "c").encode("utf-8"))
    assert size < 400_000, size
