"""The example of the README runs as written, and the package reads well in help()."""
import ast
import inspect
import os
import pydoc
import subprocess
import sys

import cdkf
from conftest import ROOT, cli

EXAMPLE = os.path.join(ROOT, "python", "examples", "plot_runs.py")


def test_the_plot_example_runs_as_written(sample, server, tmp_path):
    for preset in ("cdkf", "ab3dmot"):
        cli("submit", "--det", f"ego={sample['ego']}", "--det", f"1={sample['1']}", "--labels",
            sample["labels"], "--seqmap", sample["seqmap"], "--name", preset, "--preset", preset,
            "--partition", server["partition"])
    results = tmp_path / "out"
    cli("track", "--det", f"ego={sample['ego']}", "--det", f"1={sample['1']}", "--seqmap",
        sample["seqmap"], "--out", results)
    png = tmp_path / "runs.png"
    r = subprocess.run(["/usr/bin/python3", EXAMPLE, "--results", str(results), "--labels",
                        sample["labels"], "--seqmap", sample["seqmap"], "--db", server["db"],
                        "--metric", "hota", "--out", str(png)],
                       capture_output=True, text=True, env=os.environ, timeout=300)
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = r.stdout.splitlines()
    assert len(lines) == 4 and "run 1 cdkf" in lines[0] and "run 2 ab3dmot" in lines[1]
    hota = cdkf.evaluate(results, sample["labels"], sample["seqmap"], protocol="3d")["metrics"]["hota"]
    assert f"hota {hota:6.2f}" in lines[2]


def test_every_public_name_has_a_docstring_and_help_reads_well():
    for name in cdkf.__all__:
        obj = getattr(cdkf, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), name
    text = pydoc.render_doc(cdkf.evaluate, renderer=pydoc.plaintext)
    for word in ("results", "labels", "seqmap", "protocol", "iou", "cdkf eval --json", "HOTA"):
        assert word in text, word
    assert "Tracker" in pydoc.render_doc(cdkf, renderer=pydoc.plaintext)


def test_the_stubs_name_every_function_of_the_extension():
    stub = os.path.join(ROOT, "python", "cdkf", "_cdkf.pyi")
    tree = ast.parse(open(stub).read())
    declared = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    from cdkf import _cdkf
    public = {n for n in dir(_cdkf) if not n.startswith("_") and callable(getattr(_cdkf, n))}
    assert public == declared
    assert os.path.exists(os.path.join(os.path.dirname(cdkf.__file__), "py.typed"))
