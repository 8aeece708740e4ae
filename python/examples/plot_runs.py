#!/usr/bin/python3
"""Evaluate a folder of tracker results and plot one metric of it beside the runs of a
cdkf-server database, with matplotlib.

    /usr/bin/python3 python/examples/plot_runs.py --results out/ --labels data/sample/label \
        --seqmap data/sample/seqmap.txt --db runs.db --metric hota --out runs.png

The folder is evaluated with the protocol of cdkf submit's runs (3d), so that its bar and the
runs' bars measure the same thing.
"""
import argparse

import matplotlib

matplotlib.use("Agg")  # a file, no window
import matplotlib.pyplot as plt

import cdkf


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", required=True, help="folder of result files SSSS.txt")
    p.add_argument("--labels", required=True, help="folder of KITTI tracking label files")
    p.add_argument("--seqmap", required=True, help="seqmap file")
    p.add_argument("--db", help="a cdkf-server database: plot its complete runs too")
    p.add_argument("--metric", default="hota", help="a key of cdkf eval --json (hota, samota...)")
    p.add_argument("--out", default="runs.png", help="the PNG to write")
    a = p.parse_args()

    names, values = [], []
    if a.db:
        history = cdkf.History(a.db)
        for run in history.runs(status="complete", sort="id")["runs"]:
            names.append(f"run {run['id']}\n{run['preset']}")
            values.append(history.metrics(run["id"], protocol="3d")[a.metric])
    folder = cdkf.evaluate(a.results, a.labels, a.seqmap, protocol="3d")
    names.append(a.results.rstrip("/").split("/")[-1] or a.results)
    values.append(folder["metrics"][a.metric])

    fig, ax = plt.subplots(figsize=(1.6 + 1.1 * len(values), 3.6))
    bars = ax.bar(range(len(values)), values, color="#0072B2")
    bars[-1].set_color("#E69F00")  # the folder just evaluated
    ax.bar_label(bars, fmt="%.2f")
    ax.set_xticks(range(len(values)), names)
    ax.set_ylabel(f"{a.metric} [%] (protocol 3d)")
    ax.set_ylim(0, 100)
    ax.set_title(f"{a.metric} of {folder['sequences']} sequences, {folder['frames']} frames")
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    for n, v in zip(names, values):
        print(f"{n.replace(chr(10), ' '):>24}  {a.metric} {v:6.2f}")
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()
