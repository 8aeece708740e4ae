"""numpy structured arrays of the file formats, and their matrices for the C++ side.

A detection array has the fields of an AB3DMOT detection file (``DETECTION_FIELDS``), a
tracking array those of a KITTI tracking label or result file (``TRACKING_FIELDS``; ``score``
is -1 in a label file). The C++ side takes float64 matrices in the file's column order and reads
them with the file readers, so an array is checked, and reads, exactly as the file would.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

# AB3DMOT detection file columns, in the file's order: frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,
# ry,alpha (type 1 Pedestrian, 2 Car, 3 Cyclist).
DETECTION_FIELDS = ("frame", "type", "x1", "y1", "x2", "y2", "score", "h", "w", "l", "x", "y",
                    "z", "ry", "alpha")
DETECTION_DTYPE = np.dtype([(f, np.int32 if f in ("frame", "type") else np.float64)
                            for f in DETECTION_FIELDS])
# Defaults of the columns a detector need not give (frame: the step's; the 2D box and alpha are
# not used by the tracker).
_DETECTION_DEFAULTS = {"frame": 0, "type": 2, "x1": 0.0, "y1": 0.0, "x2": 0.0, "y2": 0.0,
                       "alpha": 0.0}

# KITTI tracking columns: frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry
# [score]. The numeric ones in the matrix order of the C++ side (the type travels apart).
TRACKING_FIELDS = ("frame", "id", "type", "truncated", "occluded", "alpha", "x1", "y1", "x2", "y2",
                   "h", "w", "l", "x", "y", "z", "ry", "score")
_TRACKING_NUMERIC = tuple(f for f in TRACKING_FIELDS if f != "type")
_TRACKING_DEFAULTS = {"truncated": 0, "occluded": 0, "alpha": -10.0, "x1": -1.0, "y1": -1.0,
                      "x2": -1.0, "y2": -1.0, "score": -1.0}
_TYPE_WIDTH = 16


def tracking_dtype(type_width: int = _TYPE_WIDTH) -> np.dtype:
    """The dtype of a tracking array whose ``type`` holds up to ``type_width`` characters."""
    return np.dtype([(f, np.int32 if f in ("frame", "id", "truncated", "occluded")
                      else (f"U{type_width}" if f == "type" else np.float64))
                     for f in TRACKING_FIELDS])


TRACKING_DTYPE = tracking_dtype()

PathLike = Union[str, os.PathLike]


def is_path(value: Any) -> bool:
    return isinstance(value, (str, os.PathLike))


def fspath(value: PathLike) -> str:
    return os.fspath(value)


def detection_array(matrix: np.ndarray) -> np.ndarray:
    """A detection array from a matrix in the file's column order."""
    out = np.empty(len(matrix), dtype=DETECTION_DTYPE)
    for i, name in enumerate(DETECTION_FIELDS):
        out[name] = matrix[:, i]
    return out


def tracking_array(matrix: np.ndarray, types: Sequence[str]) -> np.ndarray:
    """A tracking array from the C++ side's matrix and types."""
    width = max([_TYPE_WIDTH] + [len(t) for t in types])
    out = np.empty(len(types), dtype=tracking_dtype(width))
    for i, name in enumerate(_TRACKING_NUMERIC):
        out[name] = matrix[:, i]
    out["type"] = list(types)
    return out


def _columns(array: np.ndarray, fields: Sequence[str], defaults: Mapping[str, float],
             what: str) -> np.ndarray:
    """The float64 matrix of a structured array's fields (defaults for the optional ones)."""
    names = array.dtype.names or ()
    missing = [f for f in fields if f not in names and f not in defaults]
    if missing:
        raise _input_error(f"{what}: the array has no field {', '.join(repr(m) for m in missing)} "
                           f"(fields: {', '.join(fields)})")
    matrix = np.empty((len(array), len(fields)), dtype=np.float64)
    for i, name in enumerate(fields):
        matrix[:, i] = array[name] if name in names else defaults[name]
    return matrix


def _input_error(message: str):
    from ._errors import InputError
    return InputError(message)


def detection_matrix(detections: Any, what: str) -> np.ndarray:
    """The matrix of a detection array: a structured array with DETECTION_FIELDS (the optional
    ones may be left out), or an (N, 15) array in the file's column order."""
    array = np.asarray(detections)
    if array.dtype.names is not None:
        return _columns(array.reshape(-1), DETECTION_FIELDS, _DETECTION_DEFAULTS, what)
    if array.size == 0:
        return np.zeros((0, len(DETECTION_FIELDS)))
    if array.ndim != 2 or array.shape[1] != len(DETECTION_FIELDS):
        raise _input_error(f"{what}: expected a structured array with the fields "
                           f"{', '.join(DETECTION_FIELDS)} or an (N, 15) array in that order, "
                           f"got shape {array.shape}")
    return np.asarray(array, dtype=np.float64)


def tracking_pair(objects: Any, what: str):
    """(matrix, types) of a tracking array (structured, TRACKING_FIELDS)."""
    array = np.asarray(objects)
    if array.dtype.names is None:
        if array.size == 0:
            return np.zeros((0, len(_TRACKING_NUMERIC))), []
        raise _input_error(f"{what}: expected a structured array with the fields "
                           f"{', '.join(TRACKING_FIELDS)}")
    array = array.reshape(-1)
    if "type" not in array.dtype.names:
        raise _input_error(f"{what}: the array has no field 'type'")
    types = [str(t) for t in array["type"].tolist()]
    return _columns(array, _TRACKING_NUMERIC, _TRACKING_DEFAULTS, what), types


def source(value: Any, what: str, tracking: bool):
    """A folder (str) or a dict of sequence name to matrix / (matrix, types) for the C++ side."""
    if is_path(value):
        return fspath(value)
    if not isinstance(value, Mapping):
        raise _input_error(f"{what}: expected a folder or a dict of sequence name to array, got "
                           f"{type(value).__name__}")
    out = {}
    for seq, arr in value.items():
        where = f"{what}['{seq}']"
        out[str(seq)] = tracking_pair(arr, where) if tracking else detection_matrix(arr, where)
    return out


def seqmap_arg(seqmap: Any) -> Union[str, list]:
    """A seqmap file path, or entries (name, first, last)."""
    if is_path(seqmap):
        return fspath(seqmap)
    try:
        return [(str(e[0]), int(e[1]), int(e[2])) for e in seqmap]
    except (TypeError, ValueError, IndexError) as e:
        raise _input_error(f"seqmap: expected a file or (name, first, last) entries ({e})") from None


def make_detections(x, y, z, l, w, h, ry, score, type=2, frame=0, alpha=0.0,
                    box2d: Optional[Any] = None) -> np.ndarray:
    """A detection array from a detector's columns (each a scalar or an array of N)."""
    n = len(np.atleast_1d(x))
    out = np.zeros(n, dtype=DETECTION_DTYPE)
    for name, v in (("x", x), ("y", y), ("z", z), ("l", l), ("w", w), ("h", h), ("ry", ry),
                    ("score", score), ("type", type), ("frame", frame), ("alpha", alpha)):
        out[name] = v
    if box2d is not None:
        b = np.asarray(box2d, dtype=np.float64).reshape(n, 4)
        for i, name in enumerate(("x1", "y1", "x2", "y2")):
            out[name] = b[:, i]
    return out
