#!/usr/bin/env python3
"""Writes the small two-agent sample under tests/data/sample/ (committed; rerun to regenerate).

A hand-made stand-in until the scene generator exists: cars on a straight road and a curve at
10 Hz, ground truth in KITTI tracking label format, and each agent's noisy detections (misses,
false positives, position and heading noise, scores) in AB3DMOT detection format, already in
the ego frame, with V2V4Real's axis convention (file x forward, y height, z lateral).
"""
import math
import os
import random

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "sample")


def cars_for(seq, rng):
    cars = []
    for cid in range(8):
        cars.append({
            "id": cid + 1,
            "x": rng.uniform(-40, 40), "z": rng.choice([-7.0, -3.5, 0.0, 3.5]) + rng.uniform(-0.3, 0.3),
            "v": rng.uniform(2, 12) * rng.choice([1, -1]), "yaw_rate": rng.uniform(-0.05, 0.05) if seq else 0.0,
            "accel": rng.uniform(-0.5, 0.5),
            "l": rng.uniform(3.8, 5.0), "w": rng.uniform(1.7, 2.1), "h": rng.uniform(1.4, 1.9),
            "yaw": 0.0, "start": rng.randint(0, 20), "end": rng.randint(45, 59),
        })
    return cars


def main():
    rng = random.Random(20261212)
    os.makedirs(os.path.join(OUT, "label"), exist_ok=True)
    for agent in ("ego", "1"):
        os.makedirs(os.path.join(OUT, "detection", agent), exist_ok=True)
    seqmap = []
    for seq in range(2):
        name = "%04d" % seq
        frames = 60
        seqmap.append("%s empty %06d %06d\n" % (name, 0, frames - 1))
        cars = cars_for(seq, rng)
        labels, dets = [], {"ego": [], "1": []}
        for f in range(frames):
            for c in cars:
                if f > 0:
                    c["v"] += c["accel"] * 0.1
                    c["yaw"] += c["yaw_rate"]
                    c["x"] += c["v"] * 0.1 * math.cos(c["yaw"])
                    c["z"] += c["v"] * 0.1 * math.sin(c["yaw"])
                if not (c["start"] <= f <= c["end"]):
                    continue
                y = -1.0
                labels.append("%d %d Car 0 0 0 0 0 0 0 %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n" % (
                    f, c["id"], c["h"], c["w"], c["l"], c["x"], y, c["z"], c["yaw"]))
                for agent, (ax, miss) in {"ego": (0.0, 0.12), "1": (25.0, 0.2)}.items():
                    dist = math.hypot(c["x"] - ax, c["z"])
                    if dist > 60 or rng.random() < miss + dist / 300:
                        continue
                    s = 0.1 + dist / 200
                    dets[agent].append("%d,2,0,0,0,0,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,0.000000\n" % (
                        f, min(1.0, max(0.2, rng.gauss(0.75, 0.15))),
                        c["h"] + rng.gauss(0, 0.05), c["w"] + rng.gauss(0, 0.05),
                        c["l"] + rng.gauss(0, 0.1), c["x"] + rng.gauss(0, s), y + rng.gauss(0, 0.05),
                        c["z"] + rng.gauss(0, s), c["yaw"] + rng.gauss(0, 0.03)))
            for agent in ("ego", "1"):
                if rng.random() < 0.3:  # a false positive
                    dets[agent].append("%d,2,0,0,0,0,%.6f,1.6,1.9,4.2,%.6f,-1.0,%.6f,%.6f,0.000000\n" % (
                        f, rng.uniform(0.2, 0.45), rng.uniform(-50, 50), rng.uniform(-15, 15),
                        rng.uniform(-3.1, 3.1)))
        with open(os.path.join(OUT, "label", name + ".txt"), "w") as fh:
            fh.writelines(labels)
        for agent in ("ego", "1"):
            with open(os.path.join(OUT, "detection", agent, name + ".txt"), "w") as fh:
                fh.writelines(dets[agent])
    with open(os.path.join(OUT, "seqmap.txt"), "w") as fh:
        fh.writelines(seqmap)


if __name__ == "__main__":
    main()
