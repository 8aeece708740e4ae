#!/usr/bin/python3
"""One history call from Python against the same call through the cdkf process, measured in the
same run: cdkf.History(db).runs() and `cdkf runs --db DB --json`, and with --partition
cdkf.Client(partition).runs() and `cdkf runs --partition P --json` (a running cdkf-server).

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python_calls.py --db out/demo/cdkf.sqlite \
        [--partition cdkf] [--repeat 20]
"""
import argparse
import json
import os
import statistics
import subprocess
import time

import cdkf

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def median_ms(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1000


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--db", required=True)
    p.add_argument("--partition")
    p.add_argument("--bin", default=os.path.join(ROOT, "build", "bin"))
    p.add_argument("--repeat", type=int, default=20)
    a = p.parse_args()
    cdkf_bin = os.path.join(a.bin, "cdkf")
    history = cdkf.History(a.db)

    def cli(*args):
        return json.loads(subprocess.run([cdkf_bin, "runs", *args, "--json"], check=True,
                                         capture_output=True, text=True).stdout)

    assert history.runs() == cli("--db", a.db)
    py = median_ms(history.runs, a.repeat)
    sub = median_ms(lambda: cli("--db", a.db), a.repeat)
    print(f"runs of {a.db} ({len(history.runs()['runs'])} runs), median of {a.repeat}:")
    print(f"  cdkf.History.runs()               {py:7.2f} ms")
    print(f"  cdkf runs --db --json (process)   {sub:7.2f} ms   ({sub / py:.1f}x the module)")
    if a.partition:
        client = cdkf.Client(partition=a.partition)
        py = median_ms(client.runs, a.repeat)
        sub = median_ms(lambda: cli("--partition", a.partition), a.repeat)
        print(f"  cdkf.Client.runs() over DDS        {py:7.2f} ms")
        print(f"  cdkf runs --json over DDS (process) {sub:6.2f} ms   ({sub / py:.1f}x the module)")


if __name__ == "__main__":
    main()
