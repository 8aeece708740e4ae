"""CDKF-Track from Python: cooperative 3D multi-object tracking, AB3DMOT-exact evaluation, HOTA,
and the run history, computed by the same C++ code as the ``cdkf`` command.

Data
    read_detections, write_detections   AB3DMOT detection files <-> numpy arrays
    read_labels, read_results,          KITTI tracking label / result files <-> numpy arrays
    write_labels, write_results
    read_sequences                      a folder's files over a seqmap, as a dict of arrays
    read_seqmap, make_detections        seqmaps; detections from a detector's columns
Tracking
    track(detections, seqmap, ...)      what ``cdkf track`` writes, bit for bit
    Tracker(...).step(frame)            the same tracker, one frame at a time (poses allowed)
    config(...), presets()              the active configuration (``--print-config``), presets
Evaluation
    evaluate(results, labels, seqmap)   the document ``cdkf eval --json`` prints
History and service
    History(db)                         a database file, read-only (``cdkf runs --db`` ...)
    Client(partition=...)               a cdkf-server over DDS (``cdkf submit``, ``runs`` ...)

Folders and files may be given as ``str`` or ``os.PathLike``; per-sequence data as a dict of
sequence name ("0000") to array. Errors raise ``cdkf.Error`` subclasses with the message the CLI
prints; the CLI's warnings are ``cdkf.CdkfWarning``. C++ runs with the GIL released.
"""

from __future__ import annotations

import json
import warnings as _warnings
from typing import (Any, Dict, Iterable, List, Mapping, NamedTuple, Optional, Sequence, Tuple,
                    Union)

import numpy as np

from . import _arrays, _cdkf
from ._arrays import (DETECTION_DTYPE, DETECTION_FIELDS, TRACKING_DTYPE, TRACKING_FIELDS,
                      PathLike, make_detections, tracking_dtype)
from ._errors import CdkfWarning, Error, InputError, NoServerError, ServerError
from ._history import Client, History

__version__: str = _cdkf.__version__
__all__ = [
    "DETECTION_DTYPE", "DETECTION_FIELDS", "TRACKING_DTYPE", "TRACKING_FIELDS", "tracking_dtype",
    "read_detections", "write_detections", "read_labels", "read_results", "write_labels",
    "write_results", "read_sequences", "read_seqmap", "make_detections", "SeqmapEntry",
    "track", "Tracker", "config", "presets", "evaluate", "History", "Client",
    "Error", "InputError", "NoServerError", "ServerError", "CdkfWarning",
]


def _warn(text: str, stacklevel: int = 3) -> None:
    for line in text.splitlines():
        if line.strip():
            _warnings.warn(line, CdkfWarning, stacklevel=stacklevel)


# ---- Data ---------------------------------------------------------------------------------------


class SeqmapEntry(NamedTuple):
    """One sequence of a seqmap: its name and first and last frame (inclusive)."""

    name: str
    first: int
    last: int

    @property
    def num_frames(self) -> int:
        return self.last - self.first + 1


SeqmapLike = Union[PathLike, Iterable[Sequence[Any]]]


def read_seqmap(seqmap: SeqmapLike) -> List[SeqmapEntry]:
    """The sequences of a seqmap file ("SSSS empty FIRST LAST" per line), or of (name, first,
    last) entries checked as the file would be."""
    return [SeqmapEntry(*e) for e in _cdkf.read_seqmap(_arrays.seqmap_arg(seqmap))]


def read_detections(path: PathLike) -> np.ndarray:
    """An AB3DMOT detection file as an array of DETECTION_DTYPE (a missing file is empty).

    Raises InputError naming the file, line and field of a malformed line."""
    return _arrays.detection_array(_cdkf.read_detections(_arrays.fspath(path)))


def write_detections(path: PathLike, detections: Any) -> None:
    """Writes an AB3DMOT detection file; numbers in their shortest exact form, so that
    read_detections gives back the same array. Rows the reader would refuse are refused."""
    p = _arrays.fspath(path)
    _cdkf.write_detections(p, _arrays.detection_matrix(detections, p))


def read_labels(path: PathLike) -> np.ndarray:
    """A KITTI tracking label file as an array of TRACKING_DTYPE (types lower-cased, score -1).
    A missing file raises InputError, as in cdkf eval."""
    m, types = _cdkf.read_tracking(_arrays.fspath(path), "labels")
    return _arrays.tracking_array(m, types)


def read_results(path: PathLike) -> np.ndarray:
    """A tracker result file (KITTI tracking lines with a score) as an array of TRACKING_DTYPE;
    a missing file is empty."""
    m, types = _cdkf.read_tracking(_arrays.fspath(path), "results")
    return _arrays.tracking_array(m, types)


def write_labels(path: PathLike, labels: Any) -> None:
    """Writes a KITTI tracking label file (17 fields, numbers with %f)."""
    p = _arrays.fspath(path)
    _cdkf.write_tracking(p, *_arrays.tracking_pair(labels, p), "labels")


def write_results(path: PathLike, results: Any) -> None:
    """Writes a result file as cdkf track writes one (18 fields, numbers with %f): the tracks
    of track() or Tracker.step give the bytes of cdkf track's file."""
    p = _arrays.fspath(path)
    _cdkf.write_tracking(p, *_arrays.tracking_pair(results, p), "results")


def read_sequences(folder: PathLike, seqmap: SeqmapLike,
                   kind: str = "detections") -> Dict[str, np.ndarray]:
    """folder/<seq>.txt of every seqmap sequence as {seq: array}; kind is "detections",
    "labels" or "results"."""
    readers = {"detections": read_detections, "labels": read_labels, "results": read_results}
    if kind not in readers:
        raise InputError(f"kind: '{kind}' is not one of {', '.join(readers)}")
    import os
    return {e.name: readers[kind](os.path.join(_arrays.fspath(folder), e.name + ".txt"))
            for e in read_seqmap(seqmap)}


# ---- Tracking -----------------------------------------------------------------------------------


def _config_args(preset: str, config: Union[None, Mapping[str, Any], PathLike]):
    if config is None:
        return preset, ""
    if isinstance(config, Mapping):
        return preset, json.dumps(config)
    with open(_arrays.fspath(config), encoding="utf-8") as f:
        return preset, f.read()


def presets() -> List[str]:
    """The tracker presets by name (cdkf: the project's best full method; cdkf-paper: the paper
    as written; ab3dmot: the baseline; the ablation rows of the paper's Table II)."""
    return list(_cdkf.preset_names())


def config(preset: str = "cdkf",
           config: Union[None, Mapping[str, Any], PathLike] = None) -> Dict[str, Any]:
    """The complete configuration of a preset, or of a configuration (a dict or a JSON file,
    which wins over the preset): what cdkf track --print-config prints."""
    return json.loads(_cdkf.config_json(*_config_args(preset, config)))


Detections = Union[PathLike, Mapping[str, Any]]


def _agents(detections: Union[Mapping[str, Detections], Sequence[Any]]) -> list:
    if isinstance(detections, Mapping):
        items = list(detections.items())
    else:
        items = list(detections)
    if not items:
        raise InputError("detections: no agent (the ego at least)")
    return [(str(name), _arrays.source(src, f"detections['{name}']", tracking=False))
            for name, src in items]


def _latency_spec(value: Union[float, Tuple[float, float]]) -> str:
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise InputError(f"agent_latency: {value!r}: expected mean_ms or (mean_ms, jitter_ms)")
        return f"{float(value[0])!r}:{float(value[1])!r}"
    return repr(float(value))


def track(detections: Union[Mapping[str, Detections], Sequence[Any]], seqmap: SeqmapLike, *,
          preset: str = "cdkf", config: Union[None, Mapping[str, Any], PathLike] = None,
          out: Optional[PathLike] = None, max_boxes: int = 1000,
          agent_delay: Optional[Mapping[str, int]] = None,
          agent_latency: Optional[Mapping[str, Union[float, Tuple[float, float]]]] = None,
          latency_seed: int = 1,
          latency_compensation: bool = True) -> Dict[str, np.ndarray]:
    """Tracks every seqmap sequence as ``cdkf track`` does (aggregate mode).

    detections: {agent name: source}, ego first, where a source is a folder of AB3DMOT
        detection files (as --det NAME=DIR) or {sequence: detection array}; boxes in the ego
        frame.
    seqmap: a seqmap file, or (name, first, last) entries.
    preset, config: the tracker (config, a dict or a JSON file, wins).
    out: also write the result files there, byte for byte those of cdkf track.
    max_boxes: detections per frame, all agents (cdkf track --max-boxes).
    agent_delay: {agent name: frames}, that agent's boxes arriving so many frames late (cdkf
        track --agent-delay): frame t gets its boxes of frame t - frames. Not the ego.
    agent_latency: {agent name: mean_ms or (mean_ms, jitter_ms)}, a random latency per capture
        (cdkf track --agent-latency), drawn from latency_seed (--latency-seed).
    latency_compensation: False fuses late boxes as they arrive (--no-latency-compensation).

    Returns {sequence: tracks}, arrays of TRACKING_DTYPE; ids continue across sequences as in
    cdkf track. Raises InputError with cdkf track's message for bad input.
    """
    tracks, warnings = _cdkf.track(*_config_args(preset, config), _agents(detections),
                                   _arrays.seqmap_arg(seqmap), int(max_boxes),
                                   _arrays.fspath(out) if out is not None else "",
                                   [f"{k}={v}" for k, v in (agent_delay or {}).items()],
                                   [f"{k}={_latency_spec(v)}"
                                    for k, v in (agent_latency or {}).items()],
                                   int(latency_seed), bool(latency_compensation))
    _warn(warnings)
    return {seq: _arrays.tracking_array(m, types) for seq, (m, types) in tracks.items()}


Pose = Sequence[float]
AgentFrame = Union[Any, "tuple[Any, Optional[Pose]]"]


class Tracker:
    """The tracker of ``cdkf track``, stepped one frame at a time.

    Stepping a sequence's frames in order gives the tracks ``cdkf track`` gives for it, bit for
    bit. One Tracker follows one sequence (ids count from first_id); its steps are serialized,
    and the GIL is released while one runs.
    """

    def __init__(self, preset: str = "cdkf",
                 config: Union[None, Mapping[str, Any], PathLike] = None, first_id: int = 1):
        self._tracker = _cdkf.Tracker(*_config_args(preset, config), int(first_id))
        self._frames = 0

    def step(self, frame: Union[Mapping[str, AgentFrame], Sequence[AgentFrame], Any],
             frame_number: Optional[int] = None) -> np.ndarray:
        """Tracks one frame and returns its tracks (TRACKING_DTYPE, frame = frame_number).

        frame: the agents' detections, ego first: a detection array (one agent), a list of them,
            or {agent name: detections}; an agent's detections may be (array, pose) with pose
            (tx, tz, yaw), the transform of the agent's boxes into the ego frame on the ground
            plane (x' = cos(yaw) x - sin(yaw) z + tx, z' = sin(yaw) x + cos(yaw) z + tz; yaw is
            added to each box's), or (array, pose, age) with age [s] how long before this frame the
            boxes were captured (a late agent's, brought to the frame's time when the
            configuration's latency compensation is on). The number of agents is fixed after the
            first step.
        frame_number: the frame the tracks are labelled with (default: steps so far).
        """
        if isinstance(frame, Mapping):
            agents = list(frame.values())
        elif isinstance(frame, np.ndarray):
            agents = [frame]
        else:
            agents = list(frame)
        n = self._frames if frame_number is None else int(frame_number)
        items = []
        for i, a in enumerate(agents):
            pose, age = None, 0.0
            if isinstance(a, tuple) and len(a) in (2, 3):
                a, pose, age = a if len(a) == 3 else (*a, 0.0)
                pose = None if pose is None else [float(p) for p in pose]
            items.append((_arrays.detection_matrix(a, f"frame {n} agent {i}"), pose, float(age)))
        m, types = self._tracker.step(items, n)
        self._frames += 1
        return _arrays.tracking_array(m, types)

    @property
    def next_id(self) -> int:
        """The id the next new track gets."""
        return self._tracker.next_id

    @property
    def frames(self) -> int:
        """Frames stepped so far."""
        return self._frames


# ---- Evaluation ---------------------------------------------------------------------------------


def evaluate(results: Union[PathLike, Mapping[str, Any]], labels: Union[PathLike, Mapping[str, Any]],
             seqmap: SeqmapLike, *, protocol: str = "ab3dmot", iou: float = 0.25,
             classes: Optional[Sequence[str]] = None, fixed: bool = False,
             metrics: Union[str, Sequence[str]] = ("ab3dmot", "hota", "identity"),
             per_recall: bool = False) -> Dict[str, Any]:
    """Evaluates tracker results against ground truth: the document ``cdkf eval --json``
    prints for the same input, number for number.

    results: a folder of result files, or {sequence: tracking array} (track()'s output).
    labels: a folder of KITTI tracking label files, or {sequence: tracking array}.
    seqmap: a seqmap file, or (name, first, last) entries.
    protocol: "ab3dmot" (AB3DMOT's evaluate.py as shipped) or "3d" (every unmatched box an FP).
    iou: 3D IoU threshold of a match (inclusive), in (0, 1].
    classes: among "car", "pedestrian", "cyclist" (default: each that has a result box).
    fixed: clear the sticky 'valid' flag and average raw scores in every pass (--fixed).
    metrics: families "ab3dmot", "hota", "identity" (a list or a comma-separated string).
    per_recall: add the recall sweep ("sweep", one entry per recall point reached) and HOTA,
        DetA, AssA, LocA per alpha ("hota_alpha").

    Returns a dict: "metrics" (sAMOTA, AMOTA, ..., HOTA, IDF1 as percentages; the mean over
    classes when several), "classes" (with several), and what was evaluated ("protocol",
    "class", "iou", "sequences", "frames", ...). Raises InputError with cdkf eval's message.
    """
    families = metrics if isinstance(metrics, str) else ",".join(metrics)
    options = {"protocol": str(protocol), "iou": float(iou),
               "classes": [str(c) for c in (classes or [])], "fixed": bool(fixed),
               "per_recall": bool(per_recall), "metrics": families}
    document, warnings = _cdkf.evaluate(_arrays.source(results, "results", tracking=True),
                                        _arrays.source(labels, "labels", tracking=True),
                                        _arrays.seqmap_arg(seqmap), options)
    _warn(warnings)
    return json.loads(document)
