"""History (a database file, read-only) and Client (a cdkf-server over DDS).

Both run the cdkf commands in process with their own option parser (``cdkf runs --json`` ...),
so a call takes the options, refuses what the command refuses with its message, and returns
the document the command prints with --json, parsed.
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings as _warnings
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _arrays, _cdkf
from ._errors import CdkfWarning, InputError, error_for


def _check(code: int, out: str, err: str) -> Any:
    """The parsed --json output of a command, or its error raised; warnings warned."""
    lines = [line for line in err.splitlines() if line.strip()]
    if code != 0:
        raise error_for(code, "\n".join(lines) or f"exit code {code}")
    for line in lines:
        if "warning:" in line:
            _warnings.warn(line, CdkfWarning, stacklevel=4)
    text = out.strip()
    if not text:
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _repeat(option: str, values: Optional[Iterable[Any]]) -> List[str]:
    return [a for v in (values or []) for a in (option, str(v))]


def _tag_list(tags: Union[None, Mapping[str, Any], Iterable[str]]) -> List[str]:
    if tags is None:
        return []
    if isinstance(tags, Mapping):
        return [f"{k}={v}" for k, v in tags.items()]
    return [str(t) for t in tags]


class History:
    """The run history of a cdkf-server's SQLite database file, opened read-only (what
    ``cdkf runs --db FILE`` and the other history commands read).

    Every method returns what the matching command prints with --json, parsed; errors raise
    cdkf.Error subclasses with the command's message (InputError for bad options or a file that
    is not a database, ServerError for a run that does not exist).
    """

    def __init__(self, db: Union[str, "os.PathLike[str]"]):
        self._db = os.fspath(db)
        if not os.path.isfile(self._db):
            raise InputError(f"cdkf runs: --db {self._db}: no such database file")

    # The options that say where the history is.
    def _where(self) -> List[str]:
        return ["--db", self._db]

    # The DDS session the calls share (a Client's); None: each call opens what it reads.
    def _connection(self) -> Optional[Any]:
        return None

    def _call(self, fn: Any, *args: Any) -> Any:
        """fn(*args, connection), once more on a new session when the shared one was lost."""
        result = fn(*args, self._connection())
        if result[0] == -1:
            self._drop_connection()
            result = fn(*args, self._connection())
        return result

    def _drop_connection(self) -> None:
        pass

    def _run(self, command: str, *args: str) -> Any:
        code, out, err = self._call(_cdkf.command, [command, *args, *self._where(), "--json"])
        return _check(code, out, err)

    def runs(self, *, name: Optional[str] = None, preset: Optional[str] = None,
             status: Optional[str] = None, since: Optional[str] = None,
             dataset: Optional[str] = None, tags: Union[None, Mapping[str, Any], Iterable[str]] = None,
             group: Optional[str] = None, where: Optional[Sequence[str]] = None,
             sort: Optional[str] = None, limit: Optional[int] = None,
             offset: Optional[int] = None, columns: Optional[Sequence[str]] = None
             ) -> Dict[str, Any]:
        """The runs that pass the filters, as ``cdkf runs --json`` (a dict with "runs").

        name: the name contains it; preset; status: running, complete, failed, interrupted;
        since: ISO-8601 date or time (UTC without a zone); dataset: the data set contains it;
        tags: KEY or KEY=VALUE each (or a dict); group: a sweep's id; where: conditions
        "KEY OP VALUE" such as "samota>=80"; sort: KEY or KEY:desc; limit, offset: a page;
        columns: the values each run carries (KEYs of where, or "tags").
        """
        args: List[str] = []
        for option, value in (("--name", name), ("--preset", preset), ("--status", status),
                              ("--since", since), ("--dataset", dataset), ("--group", group),
                              ("--sort", sort), ("--limit", limit), ("--offset", offset)):
            if value is not None:
                args += [option, str(value)]
        args += _repeat("--tag", _tag_list(tags))
        args += _repeat("--where", where)
        if columns:
            args += ["--columns", ",".join(columns)]
        return self._run("runs", *args)

    def run(self, run: int) -> Dict[str, Any]:
        """A run's whole record (configuration, agents, data, tags, note, evaluation): cdkf show."""
        return self._run("show", str(int(run)))

    def summary(self, run: int, per_sequence: bool = False) -> Dict[str, Any]:
        """A run and its evaluation: cdkf summary --json (each sequence's metrics are in
        evaluation.per_sequence either way)."""
        return self._run("summary", str(int(run)), *(["--per-sequence"] if per_sequence else []))

    def metrics(self, run: int, protocol: Optional[str] = None) -> Dict[str, Any]:
        """The run's overall metrics of one protocol (default: the run's own), a flat dict."""
        evaluation = self.summary(run).get("evaluation") or {}
        overall = evaluation.get("overall") or {}
        key = protocol or evaluation.get("protocol") or next(iter(overall), None)
        if key not in overall:
            raise InputError(f"run {run}: no metrics of protocol {key!r} "
                             f"(the run has {', '.join(overall) or 'none'})")
        return overall[key]

    def sequence_metrics(self, run: int, protocol: Optional[str] = None) -> Dict[str, Dict[str, Any]]:
        """Each sequence's metrics of one protocol (default: the run's own): {sequence: metrics}."""
        evaluation = self.summary(run).get("evaluation") or {}
        out = {}
        for seq, by_protocol in (evaluation.get("per_sequence") or {}).items():
            key = protocol or evaluation.get("protocol") or next(iter(by_protocol), None)
            if isinstance(by_protocol, Mapping) and key in by_protocol:
                out[seq] = by_protocol[key]
        return out

    def tracks(self, run: int, sequence: str, frame: Optional[int] = None) -> np.ndarray:
        """A run's tracks of one sequence (one frame with `frame`) as a tracking array, the
        rows cdkf export writes (write_results gives its file's bytes)."""
        argv = ["tracks", str(int(run)), "--sequence", str(sequence), *self._where()]
        if frame is not None:
            argv += ["--frame", str(int(frame))]
        code, pair, err = self._call(_cdkf.tracks, argv)
        if code != 0:
            raise error_for(code, err.strip())
        return _arrays.tracking_array(*pair)

    def compare(self, runs: Sequence[int], *, per_sequence: bool = False,
                metric: Optional[str] = None, group: Optional[str] = None,
                bootstrap: Optional[int] = None, seed: Optional[int] = None,
                confidence: Optional[float] = None, allow_different_data: bool = False
                ) -> Dict[str, Any]:
        """cdkf compare --json of runs (the first is the baseline) or of a sweep's group."""
        args = [str(int(r)) for r in runs]
        for option, value in (("--metric", metric), ("--group", group),
                              ("--bootstrap", bootstrap), ("--seed", seed),
                              ("--confidence", confidence)):
            if value is not None:
                args += [option, str(value)]
        if per_sequence:
            args.append("--per-sequence")
        if allow_different_data:
            args.append("--allow-different-data")
        return self._run("compare", *args)

    def close(self) -> None:
        """Nothing stays open between calls; for `with`."""

    def __enter__(self) -> "History":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"cdkf.History({self._db!r})"


class Client(History):
    """A cdkf-server over Cyclone DDS: submit runs (folders or arrays) and query its history,
    with the options, ownership and errors of the cdkf commands (NoServerError when no server
    answers, ServerError for a refusal such as another user's run).

    partition, domain, dds_config, identity, timeout (seconds) and credentials are the
    commands' --partition, --domain, --dds-config, --identity, --timeout and --credentials.
    The client joins DDS once and its calls share that session (a call that finds no server
    leaves it, and the next call joins anew); calls of one Client from several threads take
    turns, so give each thread its own Client to call in parallel.
    """

    def __init__(self, partition: str = "cdkf", *, domain: int = 0,
                 dds_config: Optional[str] = None, identity: Optional[str] = None,
                 timeout: float = 5.0, credentials: Optional[str] = None):
        self._options = ["--partition", str(partition), "--domain", str(int(domain)),
                         "--timeout", str(int(round(timeout * 1000)))]
        if dds_config:
            self._options += ["--dds-config", os.fspath(dds_config)]
        if identity:
            self._options += ["--identity", str(identity)]
        if credentials:
            self._options += ["--credentials", os.fspath(credentials)]
        self._partition = partition
        self._session: Optional[Any] = None

    def _where(self) -> List[str]:
        return list(self._options)

    def _connection(self) -> Any:
        if self._session is None or not self._session.open:
            self._session = _cdkf.Connection(self._options)
        return self._session

    def _drop_connection(self) -> None:
        self._session = None

    def close(self) -> None:
        """Leaves DDS (a later call joins again)."""
        self._session = None

    def status(self) -> Dict[str, Any]:
        """cdkf status --json: the server's version, runs in progress, time per stage."""
        return self._run("status")

    def submit(self, detections: Union[Mapping[str, Any], Sequence[Any]], seqmap: Any, *,
               name: str, labels: Any = None, preset: str = "cdkf",
               config: Union[None, Mapping[str, Any], str, "os.PathLike[str]"] = None,
               tags: Union[None, Mapping[str, Any], Iterable[str]] = None, note: Optional[str] = None,
               dataset: Optional[str] = None, batch_frames: Optional[int] = None,
               window: Optional[int] = None) -> Dict[str, Any]:
        """Submits a run and waits for its evaluation: cdkf submit --json ({"run", "evaluation"}).

        detections: {agent name: folder or {sequence: detection array}}, ego first, boxes in the
            ego frame (as track()); labels: a label folder or {sequence: tracking array} (scores
            the run); seqmap: a seqmap file or (name, first, last) entries; dataset: the data set
            the run records (default: the seqmap file, or "python" for entries). The run's
            credential is kept as cdkf submit keeps it, so tag() and delete() of it work.
        """
        from . import _agents  # the same agent sources as track()
        agents = _agents(detections)
        argv = ["submit", "--name", str(name), "--preset", str(preset), *self._where(), "--json"]
        argv += _repeat("--tag", _tag_list(tags))
        if note is not None:
            argv += ["--note", str(note)]
        if batch_frames is not None:
            argv += ["--batch", str(int(batch_frames))]
        if window is not None:
            argv += ["--window", str(int(window))]
        with tempfile.TemporaryDirectory(prefix="cdkf-submit-") as tmp:
            if isinstance(config, Mapping):
                path = os.path.join(tmp, "config.json")
                with open(path, "w", encoding="utf-8") as f:
                    json.dump(config, f)
                argv += ["--config", path]
            elif config is not None:
                argv += ["--config", os.fspath(config)]
            seq = _arrays.seqmap_arg(seqmap)
            label_source = None if labels is None else _arrays.source(labels, "labels", True)
            record = dataset if dataset is not None else (seq if isinstance(seq, str) else "python")
            code, out, err = self._call(_cdkf.submit_arrays, argv, record, agents, seq,
                                        label_source)
        return _check(code, out, err)

    def abort(self, run: int, reason: Optional[str] = None) -> Any:
        """Aborts a run in progress of this user's (cdkf abort)."""
        return self._run("abort", str(int(run)), *(["--reason", reason] if reason else []))

    def tag(self, run: int, tags: Union[None, Mapping[str, Any], Iterable[str]] = None, *,
            remove: Optional[Iterable[str]] = None, note: Optional[str] = None) -> Any:
        """Sets tags KEY=VALUE, removes tags, or replaces the note of a run (cdkf tag)."""
        args = [str(int(run)), *_tag_list(tags), *_repeat("--remove", remove)]
        if note is not None:
            args += ["--note", note]
        return self._run("tag", *args)

    def delete(self, run: int) -> Any:
        """Deletes a run of this user's (cdkf delete)."""
        return self._run("delete", str(int(run)))

    def __repr__(self) -> str:
        return f"cdkf.Client(partition={self._partition!r})"
