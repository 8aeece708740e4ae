"""cdkf.track and cdkf.Tracker give what cdkf track writes, bit for bit."""
import os
import threading

import numpy as np
import pytest

import cdkf
from conftest import cli


def cli_track(sample, out, *extra):
    cli("track", "--det", f"ego={sample['ego']}", "--det", f"1={sample['1']}", "--seqmap",
        sample["seqmap"], "--out", out, *extra)


def read(path):
    with open(path, "rb") as f:
        return f.read()


@pytest.mark.parametrize("preset", ["cdkf", "cdkf-paper", "ab3dmot"])
def test_track_writes_the_files_of_cdkf_track(sample, tmp_path, preset):
    cli_track(sample, tmp_path / "cli", "--preset", preset)
    tracks = cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"], preset=preset,
                        out=tmp_path / "py")
    for seq in ("0000", "0001", "0002"):
        expected = read(tmp_path / "cli" / f"{seq}.txt")
        assert read(tmp_path / "py" / f"{seq}.txt") == expected, seq
        cdkf.write_results(tmp_path / f"{seq}.txt", tracks[seq])  # the arrays, written
        assert read(tmp_path / f"{seq}.txt") == expected, seq
        assert len(tracks[seq]) == expected.count(b"\n")


def test_arrays_track_as_their_files(sample, tmp_path):
    from_folders = cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"])
    arrays = {agent: cdkf.read_sequences(sample[agent], sample["seqmap"]) for agent in ("ego", "1")}
    from_arrays = cdkf.track(arrays, [tuple(e) for e in cdkf.read_seqmap(sample["seqmap"])])
    for seq, t in from_folders.items():
        assert from_arrays[seq].tobytes() == t.tobytes(), seq


def test_a_config_dict_is_the_preset_it_spells(sample):
    config = cdkf.config("cdkf-paper")
    assert config == cdkf.config(config=config)
    a = cdkf.track({"ego": sample["ego"]}, sample["seqmap"], preset="cdkf-paper")
    b = cdkf.track({"ego": sample["ego"]}, sample["seqmap"], config=config)
    assert all(a[s].tobytes() == b[s].tobytes() for s in a)


def test_the_streaming_tracker_is_cdkf_track(sample, tmp_path):
    cli_track(sample, tmp_path / "cli")
    seqmap = cdkf.read_seqmap(sample["seqmap"])
    ego = cdkf.read_sequences(sample["ego"], seqmap)
    agent = cdkf.read_sequences(sample["1"], seqmap)
    first_id = 1
    for e in seqmap:  # cdkf track's ids continue across sequences
        tracker = cdkf.Tracker(preset="cdkf", first_id=first_id)
        rows = []
        for f in range(e.first, e.last + 1):
            frame = {"ego": ego[e.name][ego[e.name]["frame"] == f],
                     "1": (agent[e.name][agent[e.name]["frame"] == f], None)}
            rows.append(tracker.step(frame, frame_number=f))
        first_id = tracker.next_id
        cdkf.write_results(tmp_path / f"{e.name}.txt", np.concatenate(rows))
        assert read(tmp_path / f"{e.name}.txt") == read(tmp_path / "cli" / f"{e.name}.txt")


def test_a_late_agents_frames_stepped_with_their_age_are_cdkf_track_agent_delay(sample, tmp_path):
    k = 2
    cli_track(sample, tmp_path / "cli", "--agent-delay", f"1={k}")
    seqmap = cdkf.read_seqmap(sample["seqmap"])
    ego = cdkf.read_sequences(sample["ego"], seqmap)
    agent = cdkf.read_sequences(sample["1"], seqmap)
    first_id = 1
    for e in seqmap:
        tracker = cdkf.Tracker(preset="cdkf", first_id=first_id)
        rows = []
        for f in range(e.first, e.last + 1):
            late = agent[e.name][agent[e.name]["frame"] == f - k]  # capture f - k, 0.2 s old
            frame = {"ego": ego[e.name][ego[e.name]["frame"] == f],
                     "1": (late, None, 0.1 * k if f - k >= e.first else 0.0)}
            rows.append(tracker.step(frame, frame_number=f))
        first_id = tracker.next_id
        cdkf.write_results(tmp_path / f"{e.name}.txt", np.concatenate(rows))
        assert read(tmp_path / f"{e.name}.txt") == read(tmp_path / "cli" / f"{e.name}.txt")
    box = cdkf.make_detections(x=[1.0], y=0, z=0, l=4, w=2, h=1.5, ry=0, score=0.9)
    for bad in (-0.1, 11.0, float("nan")):
        with pytest.raises(cdkf.InputError, match="agent 1: age"):
            cdkf.Tracker().step([box, (box, None, bad)])


def test_poses_move_an_agents_boxes_into_the_ego_frame():
    box = cdkf.make_detections(x=[10.0], y=0, z=[5.0], l=4, w=2, h=1.5, ry=0.0, score=0.9)
    moved = box.copy()
    moved["x"], moved["z"], moved["ry"] = -5.0 + 3.0, 10.0 + 1.0, np.pi / 2
    a, b = cdkf.Tracker(preset="ab3dmot"), cdkf.Tracker(preset="ab3dmot")
    for f in range(4):
        ta = a.step([(box, (3.0, 1.0, np.pi / 2))], f)
        tb = b.step([moved], f)
    assert len(ta) == len(tb) == 1
    for k in ("x", "z", "ry"):
        assert ta[k][0] == pytest.approx(tb[k][0], abs=1e-9), k


def test_bad_input_raises_with_cdkf_tracks_message(sample, tmp_path):
    with pytest.raises(cdkf.InputError, match="is not a directory"):
        cdkf.track({"ego": tmp_path / "nowhere"}, sample["seqmap"])
    with pytest.raises(cdkf.InputError, match=r"detections\['ego'\]\['0000'\]:1: field 'l'"):
        d = cdkf.make_detections(x=[1.0], y=0, z=0, l=[0.0], w=2, h=1.5, ry=0, score=0.9)
        cdkf.track({"ego": {"0000": d}}, [("0000", 0, 3)])
    with pytest.raises(cdkf.InputError, match="outside the seqmap range"):
        d = cdkf.make_detections(x=[1.0], y=0, z=0, l=4, w=2, h=1.5, ry=0, score=0.9, frame=9)
        cdkf.track({"ego": {"0000": d}}, [("0000", 0, 3)])
    with pytest.raises(cdkf.InputError, match=r"the limit is 1 \(--max-boxes\)"):
        cdkf.track({"ego": sample["ego"]}, sample["seqmap"], max_boxes=1)
    with pytest.raises(cdkf.InputError, match="unknown preset|preset"):
        cdkf.Tracker(preset="nonsense")
    with pytest.raises(cdkf.InputError, match="config"):
        cdkf.Tracker(config={"tracker": {"max_age": "many"}})
    t = cdkf.Tracker()
    t.step([cdkf.make_detections(x=[], y=[], z=[], l=[], w=[], h=[], ry=[], score=[])] * 2)
    with pytest.raises(cdkf.InputError, match="agents"):
        t.step([cdkf.make_detections(x=[], y=[], z=[], l=[], w=[], h=[], ry=[], score=[])])
    with pytest.raises(cdkf.InputError, match="first_id"):
        cdkf.Tracker(first_id=0)
    with pytest.raises(cdkf.InputError, match="pose"):
        cdkf.Tracker().step([(cdkf.make_detections(x=[1.0], y=0, z=0, l=4, w=2, h=1.5, ry=0,
                                                   score=0.9), (1e300, 0.0, 0.0))])
    with pytest.raises(cdkf.InputError, match="pose"):
        cdkf.Tracker().step([(cdkf.make_detections(x=[1.0], y=0, z=0, l=4, w=2, h=1.5, ry=0,
                                                   score=0.9), (0.0, float("nan"), 0.0))])


def test_a_sequence_without_detections_warns_as_the_cli_does(tmp_path):
    with pytest.warns(cdkf.CdkfWarning, match="sequence 0000 has no detections"):
        out = cdkf.track({"ego": {}}, [("0000", 0, 2)])
    assert len(out["0000"]) == 0


def test_threads_track_at_once_and_get_the_same_tracks(sample):
    expected = cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"])
    results = [None] * 4

    def work(i):
        results[i] = cdkf.track({"ego": sample["ego"], "1": sample["1"]}, sample["seqmap"])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert all(r[s].tobytes() == expected[s].tobytes() for s in expected)


def test_an_agent_delay_is_the_agents_boxes_shifted(sample, tmp_path):
    k = 2
    cli_track(sample, tmp_path / "plain", "--agent-delay", f"1={k}", "--no-latency-compensation")
    cli_track(sample, tmp_path / "cli", "--agent-delay", f"1={k}")
    seqmap = cdkf.read_seqmap(sample["seqmap"])
    late = {}  # vehicle 1's boxes of frame t - k given at frame t, built by hand
    for e in seqmap:
        d = cdkf.read_detections(os.path.join(sample["1"], e.name + ".txt"))
        d = d[d["frame"] + k <= e.last]
        d["frame"] += k
        late[e.name] = d
    # Boxes that carry no age are fused as they are: the uncompensated run.
    cdkf.track({"ego": sample["ego"], "1": late}, seqmap, out=tmp_path / "by-hand")
    both = {"ego": sample["ego"], "1": sample["1"]}
    delayed = cdkf.track(both, seqmap, agent_delay={"1": k})
    plain = cdkf.track(both, seqmap, agent_delay={"1": k}, latency_compensation=False)
    for e in seqmap:
        expected = read(tmp_path / "plain" / f"{e.name}.txt")
        assert read(tmp_path / "by-hand" / f"{e.name}.txt") == expected, e.name
        assert plain[e.name].tobytes() == cdkf.read_results(
            tmp_path / "plain" / f"{e.name}.txt").tobytes()
        assert delayed[e.name].tobytes() == cdkf.read_results(
            tmp_path / "cli" / f"{e.name}.txt").tobytes()
    # Compensation moves the late boxes; in time, it changes nothing.
    assert any(delayed[s].tobytes() != plain[s].tobytes() for s in delayed)
    in_time = cdkf.track(both, seqmap)
    in_time_off = cdkf.track(both, seqmap, latency_compensation=False)
    assert all(in_time[s].tobytes() == in_time_off[s].tobytes() for s in in_time)
    assert any(in_time[s].tobytes() != delayed[s].tobytes() for s in in_time)
    for bad, message in (({"ego": 1}, "is the ego"), ({"2": 1}, "not one of the agents"),
                         ({"1": -1}, "whole number of frames")):
        with pytest.raises(cdkf.InputError, match=message):
            cdkf.track(both, seqmap, agent_delay=bad)
    r = cli("track", "--det", f"ego={sample['ego']}", "--seqmap", sample["seqmap"], "--out",
            tmp_path / "x", "--agent-delay", "ego=1", check=False)
    assert r.returncode == 2 and "--agent-delay 'ego=1'" in r.stderr


def test_an_agent_latency_is_drawn_per_capture_from_its_seed(sample, tmp_path):
    seqmap = cdkf.read_seqmap(sample["seqmap"])
    both = {"ego": sample["ego"], "1": sample["1"]}
    fixed = cdkf.track(both, seqmap, agent_delay={"1": 2})
    # A latency of exactly two frame periods without jitter is the fixed delay.
    assert all(cdkf.track(both, seqmap, agent_latency={"1": 200})[s].tobytes() ==
               fixed[s].tobytes() for s in fixed)
    cli_track(sample, tmp_path / "cli", "--agent-latency", "1=150:80", "--latency-seed", "3")
    jittered = cdkf.track(both, seqmap, agent_latency={"1": (150, 80)}, latency_seed=3)
    for e in seqmap:
        assert jittered[e.name].tobytes() == cdkf.read_results(
            tmp_path / "cli" / f"{e.name}.txt").tobytes(), e.name
    other = cdkf.track(both, seqmap, agent_latency={"1": (150, 80)}, latency_seed=4)
    assert any(other[s].tobytes() != jittered[s].tobytes() for s in jittered)
    with pytest.raises(cdkf.InputError, match="has both agent_delay and agent_latency"):
        cdkf.track(both, seqmap, agent_delay={"1": 1}, agent_latency={"1": 100})
    with pytest.raises(cdkf.InputError, match="the jitter"):
        cdkf.track(both, seqmap, agent_latency={"1": (100, -1)})
    r = cli("track", "--det", f"ego={sample['ego']}", "--det", f"1={sample['1']}", "--seqmap",
            sample["seqmap"], "--out", tmp_path / "x", "--agent-latency", "1=fast", check=False)
    assert r.returncode == 2 and "--agent-latency '1=fast': the mean latency" in r.stderr
