"""cdkf.evaluate returns the document of cdkf eval --json, number for number."""
import json
import os
import threading
import time

import numpy as np
import pytest

import cdkf
from conftest import cli, cli_json


@pytest.fixture
def results(sample, tmp_path):
    out = tmp_path / "results"
    cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"], out=out)
    return str(out)


@pytest.mark.parametrize("options,flags", [
    ({}, []),
    ({"protocol": "3d", "iou": 0.5}, ["--protocol", "3d", "--iou", "0.5"]),
    ({"per_recall": True}, ["--per-recall"]),
    ({"fixed": True, "metrics": "hota"}, ["--fixed", "--metrics", "hota"]),
    ({"classes": ["car", "pedestrian"], "metrics": ["ab3dmot", "identity"]},
     ["--class", "car", "--class", "pedestrian", "--metrics", "ab3dmot,identity"]),
])
def test_evaluate_is_cdkf_eval_json(sample, results, options, flags):
    expected = cli_json("eval", "--labels", sample["labels"], "--seqmap", sample["seqmap"],
                        "--results", results, *flags)
    got = cdkf.evaluate(results, sample["labels"], sample["seqmap"], **options)
    assert got == expected
    assert json.dumps(got, sort_keys=True) == json.dumps(expected, sort_keys=True)


def test_arrays_evaluate_as_their_files(sample, results):
    expected = cdkf.evaluate(results, sample["labels"], sample["seqmap"], per_recall=True)
    res = cdkf.read_sequences(results, sample["seqmap"], kind="results")
    lab = cdkf.read_sequences(sample["labels"], sample["seqmap"], kind="labels")
    assert cdkf.evaluate(res, lab, sample["seqmap"], per_recall=True) == expected
    # The tracks of cdkf.track hold all their digits; they are evaluated as their result files
    # (six decimals), so the numbers are those of cdkf track + cdkf eval.
    tracks = cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"])
    assert cdkf.evaluate(tracks, sample["labels"], sample["seqmap"], per_recall=True) == expected


def test_bad_input_raises_with_cdkf_evals_message(sample, results, tmp_path):
    with pytest.raises(cdkf.InputError, match="cdkf eval: --metrics: unknown metrics 'mota'"):
        cdkf.evaluate(results, sample["labels"], sample["seqmap"], metrics="mota")
    with pytest.raises(cdkf.InputError, match="--protocol"):
        cdkf.evaluate(results, sample["labels"], sample["seqmap"], protocol="2d")
    with pytest.raises(cdkf.InputError, match="--iou"):
        cdkf.evaluate(results, sample["labels"], sample["seqmap"], iou=0)
    with pytest.raises(cdkf.InputError, match="--class"):
        cdkf.evaluate(results, sample["labels"], sample["seqmap"], classes=["truck"])
    with pytest.raises(cdkf.InputError, match="is not a directory"):
        cdkf.evaluate(tmp_path / "nowhere", sample["labels"], sample["seqmap"])
    with pytest.raises(cdkf.InputError, match=r"labels\['0000'\]: no such sequence"):
        cdkf.evaluate(results, {}, [("0000", 0, 39)])
    res = cdkf.read_results(os.path.join(results, "0000.txt"))
    res["id"][1] = res["id"][0]  # a track id twice in one frame
    res["frame"][1] = res["frame"][0]
    with pytest.raises(cdkf.InputError, match=r"results\['0000'\]"):
        cdkf.evaluate({"0000": res}, sample["labels"], [("0000", 0, 39)])
    cli_message = cli("eval", "--labels", sample["labels"], "--seqmap", sample["seqmap"],
                      "--results", results, "--metrics", "mota", check=False).stderr.strip()
    with pytest.raises(cdkf.InputError) as e:
        cdkf.evaluate(results, sample["labels"], sample["seqmap"], metrics="mota")
    assert str(e.value) == cli_message


def test_a_missing_result_file_warns_as_the_cli_does(sample, tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.warns(cdkf.CdkfWarning, match="0000.txt is missing; sequence 0000 has no tracks"):
        doc = cdkf.evaluate(tmp_path / "empty", sample["labels"], sample["seqmap"])
    assert doc["metrics"]["tp"] == 0


def big_scene(folder, frames=3000, objects=20, seed=1):
    """Ground truth and noisy results of many frames written to folder/{labels,results}: an
    evaluation of about a second. Returns (results, labels, seqmap)."""
    rng = np.random.default_rng(seed)
    n = frames * objects
    gt = np.zeros(n, dtype=cdkf.TRACKING_DTYPE)
    gt["frame"] = np.repeat(np.arange(frames), objects)
    gt["id"] = np.tile(np.arange(objects), frames)
    gt["type"] = "car"
    gt["x"] = np.tile(np.arange(objects) * 8.0, frames) + 0.01 * gt["frame"]
    gt["z"] = 10.0
    gt["h"], gt["w"], gt["l"] = 1.5, 1.8, 4.2
    gt["alpha"], gt["x1"], gt["y1"], gt["x2"], gt["y2"] = 0, 0, 0, 100, 100
    res = gt.copy()
    res["x"] += rng.normal(0, 0.3, n)
    res["score"] = rng.uniform(0.1, 1.0, n)
    for kind, rows in (("labels", gt), ("results", res)):
        os.makedirs(os.path.join(folder, kind))
        (cdkf.write_labels if kind == "labels" else cdkf.write_results)(
            os.path.join(folder, kind, "0000.txt"), rows)
    return (os.path.join(folder, "results"), os.path.join(folder, "labels"),
            [("0000", 0, frames - 1)])


class Counter:
    """A Python thread counting as fast as it can while it runs (a `with` block)."""

    def __init__(self):
        self.counted = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._count)

    def _count(self):
        while not self._stop.is_set():
            self.counted += 1

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def test_the_gil_is_released_while_cpp_evaluates(tmp_path):
    res, gt, seqmap = big_scene(tmp_path)
    with Counter() as free:  # its rate while the main thread waits
        time.sleep(0.2)
    rate = free.counted / 0.2
    with Counter() as beside:
        t0 = time.perf_counter()
        cdkf.evaluate(res, gt, seqmap, metrics="ab3dmot")
        elapsed = time.perf_counter() - t0
        during = beside.counted
    # From folders nearly all the work (reading, parsing, evaluating) is C++: with the GIL held
    # the counting thread would stand still for all of it.
    share = during / (rate * elapsed)
    print(f"evaluate took {elapsed:.3f} s; beside it a Python thread counted at {share:.2f} of "
          f"its free rate ({rate:.0f}/s)")
    assert share > 0.25


def test_two_threads_evaluate_in_parallel_and_agree(tmp_path):
    res, gt, seqmap = big_scene(tmp_path, frames=1500)
    expected = cdkf.evaluate(res, gt, seqmap)
    t0 = time.perf_counter()
    cdkf.evaluate(res, gt, seqmap)
    cdkf.evaluate(res, gt, seqmap)
    serial = time.perf_counter() - t0
    docs = [None, None]

    def work(i):
        docs[i] = cdkf.evaluate(res, gt, seqmap)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    parallel = time.perf_counter() - t0
    assert docs == [expected, expected]
    # Reported, not asserted (speed is for benchmarks): on 2 free cores about 0.5.
    print(f"two evaluations: {serial:.3f} s one after the other, {parallel:.3f} s in two threads "
          f"({parallel / serial:.2f})")
