#!/usr/bin/python3
"""cdkf.evaluate against cdkf eval on a whole split, measured in the same run.

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_evaluate.py \
        --data ../shared/data/v2v4real/train [--reference ../shared/reference] [--repeat 5]

Tracks the split once with cdkf track (preset cdkf), then times, alternately, `cdkf eval --json`
as a process (what a script that shells out waits for) and cdkf.evaluate in this process, from the
folder and from arrays already in memory; prints the medians and their ratios, and checks that
the documents are equal. With --reference, also evaluates the AB3DMOT fixture's tracker output
and compares with the metrics the original evaluator printed (metrics.csv).
"""
import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import cdkf

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def timed(fn):
    t0 = time.perf_counter()
    value = fn()
    return time.perf_counter() - t0, value


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a split in the V2V4Real layout")
    p.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    p.add_argument("--reference", help="shared/reference (the AB3DMOT fixture)")
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()
    cdkf_bin = os.path.join(a.bin, "cdkf")
    labels, seqmap = os.path.join(a.data, "label"), os.path.join(a.data, "seqmap.txt")
    with tempfile.TemporaryDirectory() as tmp:
        results = os.path.join(tmp, "results")
        dets = [f"--det={n}={os.path.join(a.data, 'detection', n)}" for n in ("ego", "1")]
        subprocess.run([cdkf_bin, "track", *dets, "--seqmap", seqmap, "--out", results],
                       check=True, capture_output=True)
        argv = [cdkf_bin, "eval", "--labels", labels, "--seqmap", seqmap, "--results", results,
                "--json"]
        res_arrays = cdkf.read_sequences(results, seqmap, kind="results")
        lab_arrays = cdkf.read_sequences(labels, seqmap, kind="labels")
        cli_t, py_t, arr_t = [], [], []
        for _ in range(a.repeat):
            t, out = timed(lambda: subprocess.run(argv, check=True, capture_output=True).stdout)
            cli_t.append(t)
            t, doc = timed(lambda: cdkf.evaluate(results, labels, seqmap))
            py_t.append(t)
            t, doc_arrays = timed(lambda: cdkf.evaluate(res_arrays, lab_arrays, seqmap))
            arr_t.append(t)
        expected = json.loads(out)
        cli_m, py_m, arr_m = (statistics.median(x) for x in (cli_t, py_t, arr_t))
        print(f"{expected['sequences']} sequences, {expected['frames']} frames, "
              f"median of {a.repeat}:")
        print(f"  cdkf eval --json (process)      {cli_m * 1000:8.1f} ms")
        print(f"  cdkf.evaluate(folders)          {py_m * 1000:8.1f} ms   "
              f"{py_m / cli_m:.2f}x of cdkf eval")
        print(f"  cdkf.evaluate(arrays)           {arr_m * 1000:8.1f} ms   "
              f"{arr_m / cli_m:.2f}x of cdkf eval")
        print(f"  documents equal: folders {doc == expected}, arrays {doc_arrays == expected}")
        print(f"  sAMOTA {expected['metrics']['samota']:.2f}  HOTA {expected['metrics']['hota']:.2f}"
              f"  IDF1 {expected['metrics']['idf1']:.2f}")
    if a.reference:
        fixture = os.path.join(a.reference, "v2v4real-train-subset")
        rows = list(csv.DictReader(open(os.path.join(fixture, "metrics.csv"))))
        t, doc = timed(lambda: cdkf.evaluate(os.path.join(fixture, "tracker", "aggregated"),
                                             labels, os.path.join(fixture, "seqmap.txt"),
                                             metrics="ab3dmot"))
        row = next(r for r in rows if r.get("run") == "aggregated" and r.get("mode") == "shipped")
        fractions = ("samota", "amota", "amotp", "mota", "motp", "mt", "ml")
        counts = ("ids", "frag", "tp", "fp", "fn")
        keys = [k for k in row if k.lower() in fractions + counts]
        mine = {k: (f"{doc['metrics'][k.lower()] / 100:.4f}" if k.lower() in fractions
                    else str(doc['metrics'][k.lower()])) for k in keys}
        same = all(mine[k] == row[k] for k in keys)
        print(f"AB3DMOT fixture (run A, shipped), cdkf.evaluate in {t * 1000:.1f} ms:")
        for k in keys:
            print(f"  {k:7} original evaluator {row[k]:>10}   cdkf.evaluate {mine[k]:>10}")
        print(f"  all {len(keys)} equal as printed: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
