"""The example notebooks (examples/*.ipynb) run at their quick sizes in a kernel of this Python: no error, a figure from each figure cell, and one number each checked here."""

import json
import re
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: The kernelspec the tests write: this interpreter, whatever kernels the machine has.
KERNEL = "scara-cosim-tests"
#: A float as repr writes it.
NUMBER = r"(-?[0-9][0-9.e+-]*)"
#: The notebooks' quick length of a run (their sizes cell, under SCARA_COSIM_QUICK=1).
QUICK_T_END = 5.0
#: The notebooks without the quick reproduction share one process (xdist): the kernels, and
#: the sweep's cluster, then never compete with each other for the two cores.
alone = pytest.mark.xdist_group("notebooks")


def execute(name: str, tmp_path: Path, monkeypatch, **env: str) -> nbformat.NotebookNode:
    """Run ``examples/name`` in a fresh kernel of this Python, in an empty working folder,
    with SCARA_COSIM_QUICK=1 and ``env``; returns the notebook with its outputs."""
    spec = tmp_path / "jupyter" / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "scara-cosim (tests)", "language": "python"}))
    for key, value in {"JUPYTER_PATH": str(tmp_path / "jupyter"),
                       "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime"),
                       "IPYTHONDIR": str(tmp_path / "ipython"),
                       "SCARA_COSIM_QUICK": "1", **env}.items():
        monkeypatch.setenv(key, value)
    # the kernel's own inline backend, as in Jupyter, not a backend the suite may have set
    monkeypatch.delenv("MPLBACKEND", raising=False)
    work = tmp_path / "work"
    work.mkdir()
    notebook = nbformat.read(EXAMPLES / name, as_version=4)
    NotebookClient(notebook, kernel_name=KERNEL, timeout=600,
                   resources={"metadata": {"path": str(work)}}).execute()
    check_outputs(notebook)
    return notebook


def check_outputs(notebook: nbformat.NotebookNode) -> None:
    """No cell raised, and every cell tagged "figure" shows a PNG image."""
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    errors = [f"{out.ename}: {out.evalue}" for cell in code for out in cell.outputs
              if out.output_type == "error"]
    assert errors == []
    figures = [cell for cell in code if "figure" in cell.metadata.get("tags", ())]
    assert figures, "no figure cell"
    for cell in figures:
        images = [out for out in cell.outputs if "image/png" in out.get("data", {})]
        assert images, f"no image from the figure cell {cell.source[:60]!r}"


def printed(notebook: nbformat.NotebookNode, pattern: str) -> tuple[float, ...]:
    """The numbers of the first line the notebook printed that matches ``pattern``."""
    text = "".join(out.text for cell in notebook.cells if cell.cell_type == "code"
                   for out in cell.outputs if out.output_type == "stream")
    found = re.search(pattern, text)
    assert found, (pattern, text)
    return tuple(float(g) for g in found.groups())


def _code(notebook: nbformat.NotebookNode) -> str:
    """The notebook's code as Python: its cells, each IPython magic (``%...``) a ``pass``."""
    lines = [line for cell in notebook.cells if cell.cell_type == "code"
             for line in cell.source.splitlines()]
    return "\n".join(line[:len(line) - len(line.lstrip())] + "pass"
                     if line.lstrip().startswith("%") else line for line in lines)


def test_every_notebook_is_run_here_listed_and_stored_clean():
    """A notebook in examples/ has a test here (else it would go unrun) and a line on
    docs/notebooks.md, opens with what it shows, reads its sizes from SCARA_COSIM_QUICK
    near the top, and is stored valid and without outputs."""
    names = sorted(p.name for p in EXAMPLES.glob("*.ipynb"))
    here = Path(__file__).read_text(encoding="utf-8")
    page = (EXAMPLES.parent / "docs" / "notebooks.md").read_text(encoding="utf-8")
    assert len(names) == 6
    assert [n for n in names if f'"{n}"' not in here] == []
    assert [n for n in names if f"(../examples/{n})" not in page] == []
    for name in names:
        notebook = nbformat.read(EXAMPLES / name, as_version=4)
        nbformat.validate(notebook)
        assert notebook.cells[0].cell_type == "markdown", name
        assert "SCARA_COSIM_QUICK" in notebook.cells[1].source, name
        stored = [(c.get("outputs"), c.get("execution_count")) for c in notebook.cells
                  if c.cell_type == "code"]
        assert set(map(repr, stored)) == {"([], None)"}, name


def test_the_notebooks_take_from_a_face_only_its_names():
    """What a notebook imports from a package of the project is on that package's face (a
    module's own names aside), as in the docs' examples."""
    import ast
    import importlib

    off = []
    for path in sorted(EXAMPLES.glob("*.ipynb")):
        tree = ast.parse(_code(nbformat.read(path, as_version=4)))
        for node in ast.walk(tree):
            if (isinstance(node, ast.ImportFrom) and node.module
                    and node.module.split(".")[0] == "scara_cosim"):
                module = importlib.import_module(node.module)
                off += [f"{path.name}: {node.module}.{a.name}" for a in node.names
                        if hasattr(module, "__path__") and a.name not in module.__all__]
    assert off == []


@alone
def test_the_gains_notebook_prints_the_runs_ise(tmp_path, monkeypatch):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate

    notebook = execute("01_compare_gains.ipynb", tmp_path, monkeypatch)
    (ise,) = printed(notebook, rf"mine: ISE x = {NUMBER}")
    truth = simulate(make_controller("pd", kp=(80.0, 60.0), kv=15.0), QUICK_T_END)
    assert ise == truth.metrics.ise_x


@alone
def test_the_own_controller_notebook_is_the_pd_at_ki_zero(tmp_path, monkeypatch):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate

    notebook = execute("02_own_controller.ipynb", tmp_path, monkeypatch)
    (ise,) = printed(notebook, rf"JointPID with ki = 0: ISE x = {NUMBER}")
    assert ise == simulate(make_controller("pd"), QUICK_T_END).metrics.ise_x


@alone
def test_the_controller_fmu_notebook_runs_the_exported_pd(tmp_path, monkeypatch):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate

    notebook = execute("03_controller_fmu.ipynb", tmp_path, monkeypatch)
    (ise,) = printed(notebook, rf"controller FMU: ok, coupling \S+; ISE x = {NUMBER}")
    assert ise == simulate(make_controller("pd", kp=60.0), QUICK_T_END).metrics.ise_x
    assert (tmp_path / "work" / "pd_kp60.fmu").is_file()


@alone
def test_the_sweep_notebook_gives_a_row_that_reruns_alone(tmp_path, monkeypatch):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate

    notebook = execute("04_sweep_dask.ipynb", tmp_path, monkeypatch)
    runs = printed(notebook, r"(\d+) runs in ")
    fc1, m22, ise = printed(notebook, rf"id, sample 0: fc1 = {NUMBER}, M22_0 = {NUMBER}, "
                                      rf"ISE x = {NUMBER}")
    assert runs == (8.0,)
    # the sweep's quick length, 2 s: the row's plant on its own, in this process
    again = simulate(make_controller("id"), 2.0, overrides={"fc1": fc1, "M22_0": m22})
    assert ise == again.metrics.ise_x


@alone
def test_the_tuning_notebook_prints_its_best_trials_ise(tmp_path, monkeypatch):
    from scara_cosim.control import make_controller
    from scara_cosim.sim import simulate
    from scara_cosim.study import experiment

    notebook = execute("05_tuning.ipynb", tmp_path, monkeypatch)
    kp, kv, ise = printed(notebook, rf"kp = {NUMBER}, kv = {NUMBER}, ISE = {NUMBER}")
    # a trial's ISE is experiment 1's ISE x + ISE y, at its quick length under QUICK
    run = simulate(make_controller("pd", kp=kp, kv=kv), experiment(1, quick=True).t_end)
    assert ise == run.metrics.ise_x + run.metrics.ise_y
    assert (tmp_path / "work" / "tune" / "tune.json").is_file()


def test_the_stability_notebook_finds_the_reports_poles(tmp_path, monkeypatch,
                                                        quick_reproduction):
    notebook = execute("06_stability_report.ipynb", tmp_path, monkeypatch,
                       SCARA_COSIM_RESULTS=str(quick_reproduction))
    (max_real, _) = printed(notebook, rf"pd: max Re from the API = {NUMBER}, "
                                      rf"in poles.json = {NUMBER}")
    written = json.loads((quick_reproduction / "poles.json").read_text())
    assert max_real == written["nominal"]["pd"]["max_real"]


def test_the_output_checks_catch_an_error_and_a_missing_figure():
    from nbformat.v4 import new_code_cell, new_notebook, new_output

    def notebook(*outputs):
        cell = new_code_cell("plt.plot([0, 1])", metadata={"tags": ["figure"]})
        cell.outputs = list(outputs)
        return new_notebook(cells=[cell])

    png = new_output("display_data", data={"image/png": "iVBORw0KGgo=", "text/plain": "<Figure>"})
    check_outputs(notebook(png))
    with pytest.raises(AssertionError, match="no image"):
        check_outputs(notebook(new_output("stream", name="stdout", text="drawn\n")))
    with pytest.raises(AssertionError, match="ZeroDivisionError"):
        check_outputs(notebook(png, new_output("error", ename="ZeroDivisionError",
                                               evalue="division by zero", traceback=[])))
