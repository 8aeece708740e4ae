"""The README's Python block runs as written, against a real server and its database (the
block's database and partition replaced by the test's)."""
import os
import re

from conftest import ROOT, cli


def test_the_readme_python_block_runs(sample, server, tmp_path, monkeypatch):
    readme = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    section = readme[readme.index("## Python: `import cdkf`"):]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    cli("submit", "--det", f"ego={sample['ego']}", "--labels", sample["labels"], "--seqmap",
        sample["seqmap"], "--name", "readme", "--partition", server["partition"])
    code = block.replace("out/demo/cdkf.sqlite", server["db"]).replace(
        'partition="cdkf"', f'partition="{server["partition"]}"')
    assert code != block
    monkeypatch.chdir(ROOT)  # the block's paths are the repository's
    scope = {}
    exec(compile(code, "README.md (Python block)", "exec"), scope)
    assert scope["done"]["run"]["name"] == "from python"
    assert scope["doc"]["metrics"]["samota"] > 0
    # The two agents saw the same box: one fused track (AB3DMOT outputs tracks from the first
    # frames, before min_hits).
    assert len(scope["frame_tracks"]) == 1
