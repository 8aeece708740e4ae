"""Readers and writers: the arrays hold what the files hold, the files written are the format's,
and bad input raises InputError naming the file (or array), line and field."""
import os

import numpy as np
import pytest

import cdkf


def test_detections_read_as_the_file_holds_them(sample):
    path = os.path.join(sample["ego"], "0000.txt")
    d = cdkf.read_detections(path)
    assert d.dtype == cdkf.DETECTION_DTYPE
    first = open(path).readline().strip().split(",")
    assert len(d) == sum(1 for line in open(path) if line.strip())
    assert d[0]["frame"] == int(first[0]) and d[0]["type"] == int(first[1])
    for i, name in enumerate(cdkf.DETECTION_FIELDS[2:], start=2):
        assert d[0][name] == float(first[i]), name


def test_detections_round_trip_exactly(sample, tmp_path):
    d = cdkf.read_detections(os.path.join(sample["1"], "0001.txt"))
    d["x"] += 1e-9 * np.arange(len(d))  # digits past the file's four decimals
    out = tmp_path / "0001.txt"
    cdkf.write_detections(out, d)
    back = cdkf.read_detections(out)
    assert back.tobytes() == d.tobytes()


def test_labels_and_results_round_trip(sample, tmp_path):
    labels = cdkf.read_labels(os.path.join(sample["labels"], "0000.txt"))
    assert set(labels["type"]) <= {"car", "dontcare", "van", "truck", "pedestrian", "cyclist"}
    assert (labels["score"] == -1).all()
    cdkf.write_labels(tmp_path / "l.txt", labels)
    again = cdkf.read_labels(tmp_path / "l.txt")
    for name in cdkf.TRACKING_FIELDS:
        assert (again[name] == labels[name]).all() if name == "type" else \
            np.allclose(again[name], labels[name], atol=5e-7), name
    assert open(tmp_path / "l.txt").readline().split()[2] in ("Car", "DontCare", "Van")


def test_a_missing_result_file_is_empty_and_a_missing_label_file_an_error(tmp_path):
    assert len(cdkf.read_results(tmp_path / "none.txt")) == 0
    assert len(cdkf.read_detections(tmp_path / "none.txt")) == 0
    with pytest.raises(cdkf.InputError):
        cdkf.read_labels(tmp_path / "none.txt")


def test_malformed_lines_name_the_file_line_and_field(tmp_path):
    bad = tmp_path / "0000.txt"
    bad.write_text("0,2,0,0,0,0,0.9,1.5,1.8,4.2,1,2,3,0.1,0\n0,2,0,0,0,0,0.9,1.5,x,4.2,1,2,3,0.1,0\n")
    with pytest.raises(cdkf.InputError, match=r"0000.txt:2: field 'w'"):
        cdkf.read_detections(bad)
    bad.write_text("0 1 Car 0 0 0 0 0 0 0 1.5 2.2 4.6 0 -1.2 0\n")
    with pytest.raises(cdkf.InputError, match=r"0000.txt:1: .*17"):
        cdkf.read_labels(bad)


def test_bad_arrays_raise_instead_of_crashing(tmp_path):
    d = cdkf.make_detections(x=[1.0, 2.0], y=0, z=0, l=[4.0, -1.0], w=2, h=1.5, ry=0, score=0.9)
    with pytest.raises(cdkf.InputError, match=r":2: .*'l'"):
        cdkf.write_detections(tmp_path / "d.txt", d)
    d["l"][1] = np.nan
    with pytest.raises(cdkf.InputError, match="'l'"):
        cdkf.write_detections(tmp_path / "d.txt", d)
    with pytest.raises(cdkf.InputError, match="no field 'score'"):
        cdkf.write_detections(tmp_path / "d.txt", np.zeros(2, dtype=[("x", "f8")]))
    with pytest.raises(cdkf.InputError, match="shape"):
        cdkf.write_detections(tmp_path / "d.txt", np.zeros((3, 4)))
    d["l"][1] = 4.0
    d["type"][0] = 7
    with pytest.raises(cdkf.InputError, match="unknown class id 7"):
        cdkf.write_detections(tmp_path / "d.txt", d)
    assert not (tmp_path / "d.txt").exists()  # nothing written for a refused array


def test_seqmaps_from_files_and_entries(sample):
    entries = cdkf.read_seqmap(sample["seqmap"])
    assert entries[0] == ("0000", 0, 39) and entries[0].num_frames == 40
    assert cdkf.read_seqmap([("0000", 0, 39)]) == entries[:1]
    with pytest.raises(cdkf.InputError, match="seqmap"):
        cdkf.read_seqmap([("0000", 5, 2)])
    with pytest.raises(cdkf.InputError):
        cdkf.read_seqmap([("00 00", 0, 2)])


def test_read_sequences_reads_a_folder_over_a_seqmap(sample):
    seqs = cdkf.read_sequences(sample["ego"], sample["seqmap"])
    assert list(seqs) == ["0000", "0001", "0002"]
    assert seqs["0002"].tobytes() == cdkf.read_detections(
        os.path.join(sample["ego"], "0002.txt")).tobytes()


def test_random_hostile_arrays_raise_input_error_or_work(tmp_path):
    """Garbage in every column (NaN, inf, huge, negative sizes, fractional frames): each call
    either works or raises InputError; the process never dies."""
    rng = np.random.default_rng(3)
    specials = np.array([np.nan, np.inf, -np.inf, 1e300, -1e300, 0.0, -0.0, 1e-320, 2.5, -1.0])
    for i in range(150):
        n = int(rng.integers(1, 6))
        m = rng.normal(0, 5, size=(n, len(cdkf.DETECTION_FIELDS)))
        mask = rng.random(m.shape) < 0.2
        m[mask] = rng.choice(specials, size=mask.sum())
        m[:, 0] = np.abs(np.round(m[:, 0])) if i % 3 else m[:, 0]
        m[:, 1] = rng.integers(0, 5, size=n) if i % 2 else m[:, 1]
        m[:, 7:10] = np.abs(m[:, 7:10]) if i % 4 else m[:, 7:10]
        try:
            cdkf.write_detections(tmp_path / "d.txt", m)
        except cdkf.InputError:
            pass
        try:
            tracker = cdkf.Tracker(preset=("cdkf", "ab3dmot", "cdkf-paper")[i % 3])
            for f in range(3):
                tracker.step([m, (m, (float(m[0, 10]), float(m[0, 12]), float(m[0, 13])))], f)
        except cdkf.InputError:
            pass
        t = np.zeros(n, dtype=cdkf.TRACKING_DTYPE)
        for j, name in enumerate([f for f in cdkf.TRACKING_FIELDS if f != "type"]):
            t[name] = np.nan_to_num(m[:, j % m.shape[1]], nan=0, posinf=1e9, neginf=-1e9)
        t["type"] = rng.choice(["car", "dontcare", "van", "Car", "x"], size=n)
        try:
            cdkf.evaluate({"0000": t}, {"0000": t}, [("0000", 0, 20)])
        except cdkf.InputError:
            pass
