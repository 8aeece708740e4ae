"""Fixtures of the Python package's tests: the programs built beside it, the committed sample,
the shared data where present, and a real cdkf-server on a SQLite file in a temporary folder.

ctest runs these with PYTHONPATH=build/python, CDKF_BIN_DIR (build/bin) and CDKF_SAMPLE_DIR
(data/sample) set; CDKF_DATA points at ../shared/data where it exists.
"""
import json
import os
import subprocess
import time
import uuid

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.environ.get("CDKF_BIN_DIR", os.path.join(ROOT, "build", "bin"))
SAMPLE = os.environ.get("CDKF_SAMPLE_DIR", os.path.join(ROOT, "data", "sample"))


def cli(*args, check=True):
    """Runs build/bin/cdkf ARGS; the CompletedProcess (text)."""
    r = subprocess.run([os.path.join(BIN, "cdkf"), *map(str, args)], capture_output=True,
                       text=True, timeout=600)
    if check and r.returncode != 0:
        raise AssertionError(f"cdkf {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def cli_json(*args):
    return json.loads(cli(*args, "--json").stdout)


@pytest.fixture
def sample():
    """The committed sample: detections of the ego and agent 1, labels, seqmap."""
    return {"ego": os.path.join(SAMPLE, "detection", "ego"),
            "1": os.path.join(SAMPLE, "detection", "1"),
            "labels": os.path.join(SAMPLE, "label"),
            "seqmap": os.path.join(SAMPLE, "seqmap.txt")}


@pytest.fixture
def train():
    """V2V4Real's train split in the shared data; skipped with a message without it."""
    data = os.environ.get("CDKF_DATA", "")
    split = os.path.join(data, "v2v4real", "train")
    if not data or not os.path.isdir(split):
        pytest.skip("CDKF_DATA is unset or has no v2v4real/train: the real-data test skips")
    return {"ego": os.path.join(split, "detection", "ego"),
            "1": os.path.join(split, "detection", "1"),
            "labels": os.path.join(split, "label"),
            "seqmap": os.path.join(split, "seqmap.txt")}


@pytest.fixture
def credentials(tmp_path, monkeypatch):
    """A credential folder of this test for the CLI and the module alike."""
    d = tmp_path / "credentials"
    d.mkdir()
    monkeypatch.setenv("CDKF_CREDENTIALS", str(d))
    return d


def start_server(db, partition, log_path):
    """A real cdkf-server on `db` in `partition`, once it answers `cdkf status`."""
    log = open(log_path, "a")
    proc = subprocess.Popen([os.path.join(BIN, "cdkf-server"), "--db", str(db), "--partition",
                             partition], stdout=log, stderr=subprocess.STDOUT)
    log.close()
    deadline = time.time() + 30
    while cli("status", "--partition", partition, "--timeout", "1000",
              check=False).returncode != 0:
        if proc.poll() is not None or time.time() > deadline:
            proc.kill()
            raise AssertionError("cdkf-server did not come up: " + open(log_path).read())
    return proc


def stop_server(proc):
    proc.terminate()
    proc.wait(timeout=30)


@pytest.fixture
def server(tmp_path, credentials):
    """A real cdkf-server on a SQLite file in tmp_path, alone in a fresh DDS partition."""
    db = tmp_path / "runs.db"
    partition = "pytest-" + uuid.uuid4().hex[:12]
    proc = start_server(db, partition, tmp_path / "server.log")
    try:
        yield {"db": str(db), "partition": partition, "log": tmp_path / "server.log"}
    finally:
        stop_server(proc)
