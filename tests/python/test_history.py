"""cdkf.History over a database file and cdkf.Client over DDS, against a real cdkf-server and
the CLI: the same documents, the same errors, the same ownership."""
import os

import numpy as np
import pytest

import cdkf
from conftest import cli, cli_json, start_server, stop_server


def submit_cli(sample, server, name):
    return cli_json("submit", "--det", f"ego={sample['ego']}", "--det", f"1={sample['1']}",
                    "--labels", sample["labels"], "--seqmap", sample["seqmap"], "--name", name,
                    "--partition", server["partition"])


@pytest.fixture
def runs(sample, server):
    """Run 1 submitted by the CLI from folders, run 2 by the module from arrays."""
    first = submit_cli(sample, server, "cli-run")
    client = cdkf.Client(partition=server["partition"])
    arrays = {a: cdkf.read_sequences(sample[a], sample["seqmap"]) for a in ("ego", "1")}
    labels = cdkf.read_sequences(sample["labels"], sample["seqmap"], kind="labels")
    second = client.submit(arrays, sample["seqmap"], labels=labels, name="python-run",
                           tags={"origin": "pytest"}, note="from arrays")
    return first, second, client


def test_a_run_submitted_from_arrays_is_the_run_of_its_files(runs):
    first, second, _ = runs
    assert second["run"]["name"] == "python-run"
    assert first["evaluation"]["overall"] == second["evaluation"]["overall"]
    assert first["evaluation"]["per_sequence"] == second["evaluation"]["per_sequence"]


def test_history_reads_what_the_cli_reads(runs, server, sample, tmp_path):
    db = server["db"]
    history = cdkf.History(db)
    assert history.runs() == cli_json("runs", "--db", db)
    assert history.runs(name="python", sort="id:desc", limit=1) == \
        cli_json("runs", "--db", db, "--name", "python", "--sort", "id:desc", "--limit", "1")
    assert history.runs(tags=["origin=pytest"])["runs"][0]["name"] == "python-run"
    for run in (1, 2):
        assert history.run(run) == cli_json("show", str(run), "--db", db)
        assert history.summary(run) == cli_json("summary", str(run), "--db", db)
    assert history.metrics(1) == history.summary(1)["evaluation"]["overall"]["3d"]
    assert set(history.sequence_metrics(2)) == {"0000", "0001", "0002"}
    assert history.compare([1, 2]) == cli_json("compare", "1", "2", "--db", db)
    cli("export", "1", "--db", db, "--out", tmp_path / "export")
    for seq in ("0000", "0001", "0002"):
        tracks = history.tracks(1, seq)
        assert tracks.dtype.names == cdkf.TRACKING_DTYPE.names
        cdkf.write_results(tmp_path / f"{seq}.txt", tracks)
        assert (tmp_path / f"{seq}.txt").read_bytes() == \
            (tmp_path / "export" / f"{seq}.txt").read_bytes()
    one = history.tracks(1, "0000", frame=5)
    assert (one["frame"] == 5).all() and len(one) > 0


def test_the_client_asks_the_server_what_the_cli_asks(runs, server):
    _, _, client = runs
    p = server["partition"]
    assert client.runs() == cli_json("runs", "--partition", p)
    assert client.summary(2) == cli_json("summary", "2", "--partition", p)
    record = client.run(2)["run"]
    assert record["note"] == "from arrays" and record["tags"] == {"origin": "pytest"}
    assert client.tracks(2, "0001").tobytes() == cdkf.History(server["db"]).tracks(2, "0001").tobytes()
    assert client.status()["version"]


def test_errors_are_the_clis(runs, server, tmp_path):
    db = server["db"]
    history = cdkf.History(db)
    message = cli("summary", "99", "--db", db, check=False).stderr.strip()
    with pytest.raises(cdkf.ServerError) as e:
        history.summary(99)
    assert str(e.value) == message
    # A refused option: CLI11's message, after the command's name instead of before "Run with
    # --help".
    message = cli("runs", "--db", db, "--sort", "bogus", check=False).stderr.splitlines()[0]
    with pytest.raises(cdkf.InputError) as e:
        history.runs(sort="bogus")
    assert str(e.value) == "cdkf runs: " + message
    with pytest.raises(cdkf.InputError, match="--limit"):
        history.runs(limit=-1)
    with pytest.raises(cdkf.InputError, match="no such database file"):
        cdkf.History(tmp_path / "none.db")
    (tmp_path / "not.db").write_text("not a database")
    with pytest.raises(cdkf.InputError, match="--db"):
        cdkf.History(tmp_path / "not.db").runs()
    with pytest.raises(cdkf.NoServerError):
        cdkf.Client(partition="nobody-here", timeout=0.3).runs()


def test_ownership_is_the_clis(runs, server, tmp_path):
    _, second, client = runs
    run = str(second["run"]["id"])
    stranger_dir = tmp_path / "stranger"
    stranger_dir.mkdir()
    stranger = cdkf.Client(partition=server["partition"], credentials=stranger_dir)
    message = cli("delete", run, "--partition", server["partition"], "--credentials",
                  stranger_dir, check=False).stderr.strip()
    with pytest.raises(cdkf.ServerError) as e:
        stranger.delete(int(run))
    assert str(e.value) == message
    client.tag(int(run), {"checked": "yes"})
    assert cdkf.History(server["db"]).run(int(run))["run"]["tags"]["checked"] == "yes"
    client.delete(int(run))
    assert [r["id"] for r in cdkf.History(server["db"]).runs()["runs"]] == [1]


def test_bad_submissions_raise_before_anything_is_sent(server, sample):
    client = cdkf.Client(partition=server["partition"])
    with pytest.raises(cdkf.InputError, match="--preset"):
        client.submit({"ego": sample["ego"]}, sample["seqmap"], name="x", preset="nonsense")
    with pytest.raises(cdkf.InputError, match="tag 'novalue': expected KEY=VALUE"):
        client.submit({"ego": sample["ego"]}, sample["seqmap"], name="x", tags=["novalue"])
    d = cdkf.make_detections(x=[1.0], y=0, z=0, l=[-4.0], w=2, h=1.5, ry=0, score=0.9)
    with pytest.raises(cdkf.InputError, match=r"detections\['ego'\]\['0000'\]:1"):
        client.submit({"ego": {"0000": d}}, [("0000", 0, 3)], name="x")
    assert cdkf.History(server["db"]).runs()["runs"] == []


def test_a_client_joins_anew_after_its_server_went_away(tmp_path, credentials):
    partition = "pytest-" + os.urandom(6).hex()
    proc = start_server(tmp_path / "a.db", partition, tmp_path / "a.log")
    client = cdkf.Client(partition=partition, timeout=1.0)
    try:
        assert client.runs()["runs"] == []
        stop_server(proc)
        with pytest.raises(cdkf.NoServerError):
            client.runs()
        proc = start_server(tmp_path / "a.db", partition, tmp_path / "a.log")
        assert client.runs()["runs"] == []  # a new session found the new server
    finally:
        stop_server(proc)
