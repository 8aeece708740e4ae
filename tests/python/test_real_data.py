"""On V2V4Real's train split (skipped without ../shared/data): cdkf.track writes cdkf track's
files, and cdkf.evaluate returns cdkf eval --json, for folders and for arrays."""
import filecmp
import os

import cdkf
from conftest import cli, cli_json


def test_the_train_split_tracks_and_evaluates_as_the_cli(train, tmp_path):
    agents = {"ego": train["ego"], "1": train["1"]}
    cli("track", *[f"--det={k}={v}" for k, v in agents.items()], "--seqmap", train["seqmap"],
        "--out", tmp_path / "cli")
    tracks = cdkf.track(agents, train["seqmap"], out=tmp_path / "py")
    names = sorted(os.listdir(tmp_path / "cli"))
    assert len(names) == len(cdkf.read_seqmap(train["seqmap"]))
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "cli", tmp_path / "py", names,
                                               shallow=False)
    assert mismatch == [] and errors == []
    # The arrays are the files, value for value.
    for name in names[:4]:
        from_file = cdkf.read_results(tmp_path / "cli" / name)
        assert from_file.tobytes() == tracks[name[:-4]].tobytes(), name

    expected = cli_json("eval", "--labels", train["labels"], "--seqmap", train["seqmap"],
                        "--results", tmp_path / "cli", "--per-recall")
    assert cdkf.evaluate(tmp_path / "cli", train["labels"], train["seqmap"],
                         per_recall=True) == expected
    labels = cdkf.read_sequences(train["labels"], train["seqmap"], kind="labels")
    assert cdkf.evaluate(tracks, labels, train["seqmap"], per_recall=True) == expected
