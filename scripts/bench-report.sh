#!/usr/bin/env bash
# Runs the benchmarks and renders their results as a Markdown report (default
# benchmarks/README.md). Every figure in the report is read from the benchmark output by the
# Python at the end of this script; none is typed in.
#
#   scripts/bench-report.sh [OUT]
#
# Environment:
#   CDKF_BUILD_DIR        build folder holding bin/cdkf_bench (default: build)
#   CDKF_DATA             data root with v2v4real/train (default: ../shared/data beside the repo);
#                         without it the real-data rows run on the bundled sample and say so
#   CDKF_BENCH_MIN_TIME   --benchmark_min_time of the runs [s] (default 0.1)
#   CDKF_BENCH_REPETITIONS  repetitions of the kernel and real-frame runs, reported as the
#                         median (default 5)
#   CDKF_SCALING_MAX_S    cap of the scaling rows [s per frame] (default here 10, to finish in
#                         minutes; scaling_bench.cpp alone defaults to 30)
#   CDKF_BENCH_CPU        the one core the benchmarks are pinned to (default: the last one)
#   CDKF_REPORT_RENDER_ONLY=1  render the report from the JSON of the last run, run nothing
# The raw JSON of each run is kept in $CDKF_BUILD_DIR/bench-report/.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${1:-$ROOT/benchmarks/README.md}
BUILD=${CDKF_BUILD_DIR:-build}
[[ $BUILD = /* ]] || BUILD=$ROOT/$BUILD
DATA=${CDKF_DATA:-$ROOT/../shared/data}
MIN_TIME=${CDKF_BENCH_MIN_TIME:-0.1}
REPS=${CDKF_BENCH_REPETITIONS:-5}
export CDKF_SCALING_MAX_S=${CDKF_SCALING_MAX_S:-10}
PY=/usr/bin/python3
[[ -x $PY ]] || PY=$(command -v python3)

BENCH=$BUILD/bin/cdkf_bench
CLI=$BUILD/bin/cdkf
SERVICE_JSON=$ROOT/benchmarks/service.json
RESULTS=$BUILD/bench-report
[[ -x $BENCH ]] || { echo "bench-report: $BENCH not found (build cdkf_bench first)" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "bench-report: /usr/bin/time missing (apt-get install time)" >&2; exit 2; }
mkdir -p "$RESULTS"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

if [[ -d $DATA/v2v4real/train ]]; then
  DATA=$(cd "$DATA" && pwd)
  export CDKF_DATA=$DATA
else
  unset CDKF_DATA
fi
CPU=${CDKF_BENCH_CPU:-$(($(nproc) - 1))}
PIN=()
command -v taskset > /dev/null && PIN=(taskset -c "$CPU")

if [[ -n ${CDKF_DATA:-} ]]; then
  SPLIT=$CDKF_DATA/v2v4real/train
else
  SPLIT=$ROOT/data/sample
fi
COMMANDS=$RESULTS/commands.txt  # NAME <tab> ENV <tab> COMMAND, one line per run
MEM=$RESULTS/memory.txt         # LABEL <tab> INPUT <tab> PEAK RSS [KiB] <tab> WALL TIME

# Paths in the commands printed in the report are relative to the repository root; the temporary
# folder is shown as $TMP.
rel() { local p=${1//"$ROOT"\//}; p=${p//"$WORK"/\$TMP}; echo "$p"; }
quote() { printf '%q ' "$@"; }

# run_bench NAME FILTER [FLAGS...]: one cdkf_bench run, its JSON in $RESULTS/NAME.json.
run_bench() {
  local name=$1 filter=$2
  shift 2
  local cmd=("${PIN[@]}" "$BENCH" "--benchmark_filter=$filter" "--benchmark_min_time=$MIN_TIME"
             "$@" --benchmark_format=json "--benchmark_out=$RESULTS/$name.json")
  local env_text=""
  [[ $name = real && -n ${CDKF_DATA:-} ]] && env_text="CDKF_DATA=$CDKF_DATA "
  [[ $name = scaling ]] && env_text="CDKF_SCALING_MAX_S=$CDKF_SCALING_MAX_S "
  printf '%s\t%s\t%s\n' "$name" "$env_text" "$(rel "$(quote "${cmd[@]}")")" >> "$COMMANDS"
  echo "bench-report: $name ($filter)" >&2
  local start=$SECONDS
  "${cmd[@]}" > "$RESULTS/$name.stdout.txt" 2> "$RESULTS/$name.stderr.txt"
  echo "bench-report: $name took $((SECONDS - start)) s" >&2
}

# measure_rss LABEL INPUT CMD...: peak resident memory and wall time of CMD (GNU time).
measure_rss() {
  local label=$1 input=$2
  shift 2
  printf '%s\t%s\t%s\n' memory "" "$(rel "$(quote /usr/bin/time -v "$@")")" >> "$COMMANDS"
  if /usr/bin/time -v -o "$WORK/time.txt" "$@" > "$WORK/stdout.txt" 2> "$WORK/stderr.txt"; then
    local rss wall
    rss=$(awk -F': ' '/Maximum resident set size/ {print $2}' "$WORK/time.txt")
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ {print $2}' "$WORK/time.txt")
    printf '%s\t%s\t%s\t%s\n' "$label" "$input" "$rss" "$wall" >> "$MEM"
  else
    printf '%s\t%s\tfailed\t%s\n' "$label" "$input" "$(tail -1 "$WORK/stderr.txt")" >> "$MEM"
  fi
}

# Peak resident memory of the offline tracker (cdkf track) per preset, over the whole split and
# over its longest sequence alone (equal peaks: the memory does not grow with the frames
# processed); without the cdkf binary, of one BM_Pipeline pass of cdkf_bench.
measure_memory() {
  echo "bench-report: memory" >&2
  if [[ -x $CLI ]]; then
    awk '{print $4 - $3 + 1, $0}' "$SPLIT/seqmap.txt" | sort -k1,1nr | head -1 | cut -d' ' -f2- \
      > "$WORK/longest-seqmap.txt"
    local preset scope seqmap frames sel
    for preset in ab3dmot cdkf-paper cdkf; do
      sel=(--preset "$preset")
      for scope in "longest sequence" "whole split"; do
        seqmap=$SPLIT/seqmap.txt
        [[ $scope = longest* ]] && seqmap=$WORK/longest-seqmap.txt
        frames=$(awk '{n += $4 - $3 + 1} END {print n}' "$seqmap")
        measure_rss "cdkf track, $preset" "$scope, $frames frames" "$CLI" track \
          --det "ego=$SPLIT/detection/ego" --det "1=$SPLIT/detection/1" --seqmap "$seqmap" \
          "${sel[@]}" --out "$WORK/track-$preset"
      done
    done
  else
    local i
    for i in 0 4 5; do
      measure_rss "cdkf_bench BM_Pipeline/$i (split loaded in memory)" "whole split" "$BENCH" \
        "--benchmark_filter=^BM_Pipeline/$i\$" --benchmark_min_time=0
    done
  fi
}

if [[ ${CDKF_REPORT_RENDER_ONLY:-0} != 1 ]]; then
  rm -f "$RESULTS"/*.json "$RESULTS"/*.txt
  # The commit as the runs start (the binaries should have been built from it).
  {
    echo "GIT_COMMIT=$(git -C "$ROOT" rev-parse --short HEAD 2> /dev/null || echo unknown)"
    echo "GIT_DIRTY=$(git -C "$ROOT" status --porcelain 2> /dev/null | wc -l)"
    echo "BENCH_BUILT='$(date -u -r "$BENCH" '+%Y-%m-%d %H:%M UTC')'"
    echo "RUN_DATE='$(date -u '+%Y-%m-%d %H:%M UTC')'"
  } > "$RESULTS/meta.txt"
  # Medians of REPS repetitions where a run is cheap; a scaling row carries its tracker state
  # from frame to frame and runs once.
  run_bench kernels 'BM_(Iou3d|Giou3d|Ciou3d|IouBev|LinearSumAssignment|Munkres|CiouCostMatrix|LaplacianRefine|Dbscan|Haar|LearnedKf)' \
    "--benchmark_repetitions=$REPS" --benchmark_report_aggregates_only=true
  run_bench real 'BM_(Pipeline|Ab3dmotTracker|Evaluate)' \
    "--benchmark_repetitions=$REPS" --benchmark_report_aggregates_only=true
  run_bench scaling 'BM_Scaling'
  measure_memory
fi

echo "bench-report: rendering $(rel "$OUT")" >&2
# shellcheck disable=SC1091
source "$RESULTS/meta.txt"
export GIT_COMMIT GIT_DIRTY BENCH_BUILT RUN_DATE RESULTS OUT SERVICE_JSON CPU MIN_TIME REPS ROOT
export SPLIT_REL=$(rel "$SPLIT") CLI_PRESENT=$([[ -x $CLI ]] && echo 1 || echo 0)
"$PY" - << 'PY'
import json, math, os, platform, re

R = os.environ["RESULTS"]
out_path = os.environ["OUT"]


def load(name):
    with open(os.path.join(R, name + ".json")) as f:
        return json.load(f)


kernels, real, scaling = load("kernels"), load("real"), load("scaling")
commands = {}
for line in open(os.path.join(R, "commands.txt")):
    name, env, cmd = line.rstrip("\n").split("\t")
    commands.setdefault(name, []).append(env + cmd)

TO_NS = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}


def ns(b, key="cpu_time"):
    return b[key] * TO_NS[b["time_unit"]]


def fmt_time(t_ns):
    if t_ns is None:
        return "-"
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if t_ns >= scale:
            return f"{t_ns / scale:.3g} {unit}"
    return f"{t_ns:.3g} ns"


def fmt_num(x):
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"


def runs(doc):
    """One entry per benchmark: the median of its repetitions when it was repeated."""
    medians = {b["run_name"]: b for b in doc["benchmarks"] if b.get("aggregate_name") == "median"}
    out, seen = [], set()
    for b in doc["benchmarks"]:
        name = b["run_name"]
        if name in seen or (name not in medians and b.get("run_type") != "iteration"):
            continue
        seen.add(name)
        out.append(medians.get(name, b))
    return out


def base(run_name):  # manual-time runs end in /manual_time
    return re.sub(r"/manual_time$", "", run_name)


def family(b):  # the run name without its last /argument
    return re.sub(r"/[^/]+$", "", base(b["run_name"]))


def arg(b):
    return int(re.search(r"/(?:\w+:)?(\d+)$", base(b["run_name"])).group(1))


def big_o(doc, fam):
    """Google Benchmark's fitted complexity of a family: text or None."""
    o = rms = None
    for b in doc["benchmarks"]:
        if b.get("run_type") != "aggregate" or base(b["run_name"]) != fam:
            continue
        if b.get("aggregate_name") == "BigO":
            o = b
        elif b.get("aggregate_name") == "RMS":
            rms = b["rms"]
    if o is None:
        return None
    coef = o["cpu_coefficient"] * TO_NS[o["time_unit"]]
    text = f"{fmt_time(coef)} x {o['big_o']}" if o["big_o"] != "(1)" else fmt_time(coef)
    return text + (f" (RMS {rms * 100:.0f}%)" if rms is not None else "")


def slope(points):
    """Least-squares slope of log(time) over log(n): the measured exponent."""
    pts = [(math.log(n), math.log(t)) for n, t in points if t and t > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else None


def fmt_slope(points):
    s = slope(points)
    last = slope(points[-2:]) if len(points) >= 2 else None
    if s is None:
        return "-"
    return f"{s:.2f}" + (f" (largest two: {last:.2f})" if last is not None else "")


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def cmd_block(*names):
    text = "\n".join(c for n in names for c in commands.get(n, []))
    return "```\n" + text + "\n```"


# ----------------------------------------------------------------------------- the machine
def cpu_model():
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def mem_total():
    for line in open("/proc/meminfo"):
        if line.startswith("MemTotal"):
            return f"{int(line.split()[1]) / 1024 / 1024:.1f} GiB"
    return "unknown"


def os_name():
    try:
        for line in open("/etc/os-release"):
            if line.startswith("PRETTY_NAME="):
                return line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    return platform.system()


ctx = kernels["context"]
dirty = int(os.environ["GIT_DIRTY"])
commit = os.environ["GIT_COMMIT"] + (f" (working tree: {dirty} paths modified)" if dirty else "")
date = os.environ["RUN_DATE"]

# ----------------------------------------------------------------------------- real frames
real_runs = runs(real)
pipeline = [b for b in real_runs if b["run_name"].startswith("BM_Pipeline/")]
split_label = pipeline[0]["label"].split(",")[0] if pipeline else "none"
on_real = split_label == "V2V4Real-train"
TARGET_FPS = 20000.0
target_rows = []
# The cdkf preset runs the learned filter (so does cdkf-paper).
learned = next((b for b in pipeline if b["label"].endswith("preset cdkf")), None)
if learned is None:
    target_rows.append(["cdkf + learned filter >= 20,000 frames/s, one core", "-", "not run"])
elif not on_real:
    target_rows.append(["cdkf + learned filter >= 20,000 frames/s, one core",
                        f"{learned['frames/s']:.0f} frames/s",
                        "not evaluated: ran on the bundled sample, not V2V4Real (set CDKF_DATA)"])
else:
    fps = learned["frames/s"]
    verdict = "**meets**" if fps >= TARGET_FPS else f"**misses** ({fps / TARGET_FPS * 100:.0f}% of the target)"
    target_rows.append(["cdkf + learned filter >= 20,000 frames/s, one core",
                        f"{fps:,.0f} frames/s", verdict])

# ----------------------------------------------------------------------------- service
service = None
service_path = os.environ["SERVICE_JSON"]
if os.path.exists(service_path):
    try:
        with open(service_path) as f:
            service = json.load(f)
    except ValueError as e:
        service = {"error": f"{service_path}: not JSON: {e}"}


def flatten(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flatten(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = d
    return out


def dig(d, *path):
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


if service is None:
    target_rows.append(["service >= 1/2 of its binding limit, p99 < 10 ms", "-",
                        "not evaluated: benchmarks/service.json absent"])
elif dig(service, "ratios", "of_binding") is not None:
    # cdkf_service_bench's schema: ratios.of_binding.{one_client,n_clients}.wall,
    # ratios.binding.*, targets.p99_ms_window_w = [1 client, N clients].
    clients = dig(service, "options", "clients") or "N"
    window = dig(service, "options", "window") or "W"
    p99s = dig(service, "targets", "p99_ms_window_w") or [None, None]
    p99s_w1 = dig(service, "targets", "p99_ms_window_1") or []
    for idx, (key, who) in enumerate((("one_client", "1 client"), ("n_clients", f"{clients} clients"))):
        ratio = dig(service, "ratios", "of_binding", key, "wall")
        binding = dig(service, "ratios", "binding", key)
        p99 = p99s[idx] if idx < len(p99s) else None
        if not isinstance(ratio, (int, float)) or not isinstance(p99, (int, float)):
            target_rows.append([f"service ({who}) >= 1/2 of its binding limit, p99 < 10 ms", "-",
                                "not evaluated: ratio or p99 missing in service.json"])
            continue
        ok = ratio >= 0.5 and p99 < 10
        why = ([f"ratio {ratio:.2f} < 0.5"] if ratio < 0.5 else []) + ([f"p99 {p99:.3g} ms >= 10 ms"] if p99 >= 10 else [])
        target_rows.append([f"service ({who}) >= 1/2 of its binding limit, p99 < 10 ms",
                            f"{ratio * 100:.0f}% of the {binding} limit (wall), batch p99 {p99:.3g} ms (window {window})"
                            + (f", {p99s_w1[idx]:.3g} ms (window 1)" if idx < len(p99s_w1) and isinstance(p99s_w1[idx], (int, float)) else ""),
                            "**meets**" if ok else "**misses** (" + ", ".join(why) + ")"])
else:
    target_rows.append(["service >= 1/2 of its binding limit, p99 < 10 ms", "-",
                        "not evaluated: service.json has no ratios.of_binding"])

# ----------------------------------------------------------------------------- render
md = []
w = md.append
w("# Benchmarks")
w("")
w("What is measured: the kernels of one CDKF-Track frame (box affinities, the assignment solvers, "
  "the graph-Laplacian refinement, DBSCAN, the Haar refinement, the batched learned filter); "
  "the whole pipeline per preset on the real V2V4Real training frames (two agents, 15-30 "
  "detections each); the pipeline on synthetic scenes of 10 to 5,000 cars seen by 2, 4 and 8 "
  "agents; the offline tracker's peak memory; and, when `benchmarks/service.json` exists, the "
  "service end to end. Sources: `kernels_bench.cpp`, `ab3dmot_bench.cpp`, `scaling_bench.cpp`.")
w("")
w("Targets (issue 8): the `cdkf` preset with the learned filter at least 20,000 frames/s on one "
  "core on the real frames; the service at least half the throughput of its binding limit at a "
  "per-batch latency p99 under 10 ms on loopback.")
w("")
w("Times are the CPU time of the benchmark thread (the benchmarks are single-threaded and pinned "
  "to one core; the machine may be shared, so wall time, kept in the JSON, can be longer); "
  f"kernels and real frames are the median of {os.environ['REPS']} repetitions. The two vCPUs "
  "of this machine may share a physical core with other work, which moves even CPU times by "
  "10-20% from run to run (see the load average below). "
  "This file is generated by `scripts/bench-report.sh`; every figure below is read from the "
  "benchmark output. Do not edit by hand: rerun the script.")
w("")
w("## Targets")
w("")
w(table(["target", "measured", "verdict"], target_rows))
w("")
w("## Machine")
w("")
w(table(["", ""], [
    ["CPU", f"{cpu_model()} ({ctx['num_cpus']} cores, {ctx['mhz_per_cpu']} MHz); pinned to core {os.environ['CPU']}"],
    ["memory", mem_total()],
    ["OS", os_name() + ", kernel " + platform.release()],
    ["load average at start", ", ".join(f"{x:.2f}" for x in ctx.get("load_avg", []))],
    ["Google Benchmark library", ctx.get("library_build_type", "?") + " build" +
     (" (Debian's package; the measured loop is inlined from its header, only the timer "
      "calls run in the library)" if ctx.get("library_build_type") == "debug" else "")],
    ["date", date],
    ["git commit", commit],
    ["cdkf_bench built", os.environ["BENCH_BUILT"]],
    ["min time per benchmark", os.environ["MIN_TIME"] + " s"],
]))
w("")

# Box affinities.
k_runs = runs(kernels)
w("## Kernels")
w("")
w(cmd_block("kernels"))
w("")
w("### Box affinities (time per pair)")
w("")
aff = {}
labels = {}
for b in k_runs:
    m = re.match(r"BM_(Iou3d|Giou3d|Ciou3d|IouBev)/(\d)$", b["run_name"])
    if m:
        aff[(m.group(1), int(m.group(2)))] = ns(b)
        labels[int(m.group(2))] = b.get("label", "")
kinds = sorted(labels)
w(table(["function"] + [labels[k] for k in kinds],
        [[f"`{fn}`"] + [fmt_time(aff.get((fn, k))) for k in kinds]
         for fn in ("Iou3d", "Giou3d", "Ciou3d", "IouBev") if any((fn, k) in aff for k in kinds)]))
w("")


def scaling_table(title, fams, note=""):
    by_fam = {f: {arg(b): b for b in k_runs if family(b) == f} for f in fams}
    fams = [f for f in fams if by_fam[f]]
    if not fams:
        return
    w(f"### {title}")
    w("")
    if note:
        w(note)
        w("")
    sizes = sorted({n for f in fams for n in by_fam[f]})
    rows = [[n] + [fmt_time(ns(by_fam[f][n])) if n in by_fam[f] else "-" for f in fams] for n in sizes]
    rows.append(["fitted (Google Benchmark)"] + [big_o(kernels, f) or "-" for f in fams])
    rows.append(["exponent (log-log slope)"] +
                [fmt_slope(sorted((n, ns(b)) for n, b in by_fam[f].items())) for f in fams])
    w(table(["n"] + [f"`{f.replace('BM_', '')}`" for f in fams], rows))
    w("")


scaling_table("Hungarian assignment, n x n (time per solve)",
              ["BM_LinearSumAssignment/Dense", "BM_LinearSumAssignment/FrameCiou",
               "BM_LinearSumAssignment/FrameIou", "BM_Munkres/Dense", "BM_Munkres/FrameCiou"],
              "`LinearSumAssignment` is the tracker's solver (SciPy's shortest augmenting path), "
              "`Munkres` the evaluator's (slower baseline, n <= 128). Dense: uniform random costs. "
              "Frame: n tracks and n noisy detections of them, one car per 100 m^2, cost -CIoU or "
              "1 - IoU (almost all entries exactly 1).")
scaling_table("Cost matrix of a frame (n x n CIoU)", ["BM_CiouCostMatrix"],
              "The affinity matrix every association builds before solving it.")
scaling_table("Graph-Laplacian refinement (n nodes, 2 agents, anchors)",
              ["BM_LaplacianRefine/FullyConnected", "BM_LaplacianRefine/Preset"],
              "FullyConnected: the struct defaults (every pair of nodes joined); Preset: the cdkf "
              "preset's parameters (edges lighter than its min_edge_weight dropped).")
scaling_table("DBSCAN (n points, constant density)", ["BM_Dbscan"])
haar = [b for b in k_runs if family(b) == "BM_HaarDenoise"]
if haar:
    w("### Haar refinement")
    w("")
    w(table(["window W", "time per window (one axis)"], [[arg(b), fmt_time(ns(b))] for b in haar]))
    w("")
scaling_table("Haar refinement of a frame (n tracks x 3 axes, W = 8)", ["BM_HaarTracks"])
scaling_table("Learned filter: one predict + update, n tracks in one batch", ["BM_LearnedKfStep"])

# Real frames.
w("## Pipeline on real frames (one core)")
w("")
w(cmd_block("real"))
w("")
rows = []
for b in real_runs:
    if b["run_name"].startswith(("BM_Pipeline/", "BM_Ab3dmotTracker/")):
        rows.append([f"`{b['run_name']}`", b.get("label", ""), f"{b['frames/s']:,.0f}",
                     fmt_time(ns(b)), fmt_time(ns(b, "real_time"))])
w(f"Each iteration tracks the whole split ({split_label}) once; frames/s per CPU second.")
w("")
w(table(["benchmark", "split, preset", "frames/s", "split time (CPU)", "split time (wall)"], rows))
w("")
ev = [b for b in real_runs if b["run_name"].startswith("BM_Evaluate/")]
if ev:
    w(table(["benchmark", "what", "frames/s", "time (CPU)"],
            [[f"`{b['run_name']}`", b.get("label", ""), f"{b['frames/s']:,.0f}", fmt_time(ns(b))] for b in ev]))
    w("")

# Scaling.
s_runs = runs(scaling)
w("## Scaling: synthetic scenes (time per frame)")
w("")
w(cmd_block("scaling"))
w("")
w("N cars at one car per 200 m^2 on a wrapping square, constant velocity, every agent sees every "
  "car (0.1-0.3 m noise) plus N/50 false positives; steady state after a warm-up. A size is "
  "skipped when a probe frame of it takes more than the cap of "
  f"{os.environ.get('CDKF_SCALING_MAX_S', '30')} s of CPU (the probe is killed there) or more "
  "than 8 GiB; the note says which, and what the smaller sizes extrapolate to.")
w("")
rows = []
fits = []
for fam in dict.fromkeys(family(b) for b in s_runs):
    m = re.match(r"BM_Scaling/([^/]+)/agents:(\d+)", fam)
    preset, agents = m.group(1), int(m.group(2))
    points = []
    for b in (b for b in s_runs if family(b) == fam):
        cars = int(re.search(r"cars:(\d+)", b["run_name"]).group(1))
        if b.get("error_occurred"):
            rows.append([preset, agents, cars, "-", "skipped", "-", "-", b.get("error_message", "")])
            continue
        t = ns(b, "real_time")  # manual time: the thread CPU time of the timed frames
        points.append((b["dets_per_frame"], t))
        rows.append([preset, agents, cars, f"{b['dets_per_frame']:.0f}", fmt_time(t),
                     fmt_time(t / b["dets_per_frame"]), fmt_num(1e9 / t), ""])
    fits.append([preset, agents, len(points), big_o(scaling, fam) or "-", fmt_slope(sorted(points))])
w(table(["preset", "agents", "cars", "detections/frame", "time/frame", "per detection", "frames/s", "note"], rows))
w("")
w("Fitted over the detections per frame (n), per preset and number of agents, from the sizes "
  "that ran (Google Benchmark picks the best of O(1), O(log n), O(n), O(n log n), O(n^2), "
  "O(n^3); the slope is the measured exponent):")
w("")
w(table(["preset", "agents", "sizes measured", "fitted (Google Benchmark)", "exponent (log-log slope)"], fits))
w("")

# Memory.
w("## Memory: peak resident set of the offline tracker")
w("")
w(cmd_block("memory"))
w("")
mem_rows = []
for line in open(os.path.join(R, "memory.txt")):
    label, scope, rss, wall = line.rstrip("\n").split("\t")
    rss_text = f"{int(rss) / 1024:.1f} MiB" if rss.isdigit() else rss
    mem_rows.append([label, f"{scope} ({os.environ['SPLIT_REL']})", rss_text, wall])
if os.environ["CLI_PRESENT"] != "1":
    w("The `cdkf` binary was not built, so these are `cdkf_bench` processes (one pass of the "
      "preset over the split, with the whole split loaded in memory).")
    w("")
else:
    w("`cdkf track` (the offline tracker) reads, tracks and writes one sequence at a time: when "
      "the peak over the whole split equals the peak over its longest sequence alone, the "
      "memory does not grow with the number of frames processed.")
    w("")
w(table(["process", "input", "peak RSS", "wall time"], mem_rows))
w("")

# Service.
w("## Service end to end")
w("")
if service is None:
    w("`benchmarks/service.json` is absent (it comes from `build/bin/cdkf_service_bench --json`).")
else:
    when = dig(service, "machine", "date")
    w("From `benchmarks/service.json` (written by `build/bin/cdkf_service_bench --json FILE`"
      + (f" on {when}" if when else "") + "; not rerun by this script).")
    def leaves(v, prefix=""):
        if isinstance(v, dict):
            out = []
            for k, x in v.items():
                out += leaves(x, f"{prefix}.{k}" if prefix else k)
            return out
        return [(prefix, v)]

    def cell(v):
        if isinstance(v, float):
            text = f"{v:.4g}"
        elif isinstance(v, list) and (len(v) > 8 or any(isinstance(x, (dict, list)) for x in v)):
            text = f"{len(v)} entries"
        elif isinstance(v, list):
            text = "[" + ", ".join(f"{x:.4g}" if isinstance(x, float) else str(x) for x in v) + "]"
        else:
            text = str(v)
        return text.replace("|", "\\|")

    def summary(v):
        if not isinstance(v, dict):
            return cell(v)
        flat = leaves(v)
        if len(flat) <= 10:
            return "; ".join(f"{k} = {cell(x)}" for k, x in flat)
        return f"{len(flat)} figures: " + ", ".join(f"`{k}`" for k in v)

    w("")
    w(table(["top-level key", "value"], [[f"`{k}`", summary(v)] for k, v in service.items()]))
    w("")

    # Every phase that reports frames per second, with its latency.
    def phases(v, path=""):
        if not isinstance(v, dict):
            return []
        out = [(path, v)] if "frames_per_s" in v else []
        for k, x in v.items():
            out += phases(x, f"{path}.{k}" if path else k)
        return out

    def latency(d, key):
        lat = d.get("batch_latency") or d.get("per_unit") or {}
        return f"{lat[key]:.3g} ms" if key in lat else "-"

    rows = []
    for path, d in phases(service):
        rows.append([f"`{path}`", fmt_num(d["frames_per_s"]),
                     fmt_num(d["wall_frames_per_s"]) if "wall_frames_per_s" in d else "-",
                     latency(d, "p50_ms"), latency(d, "p99_ms"),
                     f"{d['cpu_ms_per_frame']:.3g}" if "cpu_ms_per_frame" in d else
                     (f"{d['peer_cpu_ms_per_frame']:.3g}" if "peer_cpu_ms_per_frame" in d else "-")])
    if rows:
        w("Every phase with a throughput (per batch latency for the DDS and service phases, per "
          "unit for the others; CPU of the serving side):")
        w("")
        w(table(["phase", "frames/s (stream)", "frames/s (wall)", "p50", "p99", "CPU ms/frame"], rows))

    # Where a batch's time goes inside cdkf-server (its stage histograms, per service phase).
    stage_names = [("queue", "queue"), ("track", "track"), ("commit_queue", "commit queue"),
                   ("commit", "commit"), ("batch", "server total")]
    stage_rows = []
    for path, d in phases(service):
        st = d.get("server_stages") or {}
        if not st:
            continue
        cells = []
        for key, _ in stage_names:
            h = st.get(key) or {}
            cells.append(f"{h['p50_ms']:.3g} / {h['p99_ms']:.3g}" if "p50_ms" in h and "p99_ms" in h
                         else "-")
        stage_rows.append([f"`{path}`"] + cells)
    if stage_rows:
        w("")
        w("Inside the server, per batch, p50 / p99 in ms (`server_stages`: the server's stage "
          "histograms over each phase; a quantile is its bucket's upper bound, at most 19 % above "
          "it). queue: taken from DDS until a worker starts it; track: validation and tracking; "
          "commit queue: until the single SQLite writer takes it; commit: the commit and the ack; "
          "server total: taken from DDS until acked.")
        w("")
        w(table(["phase"] + [label for _, label in stage_names], stage_rows))
w("")

# Measurements behind design choices, recorded when each was made: copied, not measured here.
design_path = os.path.join(os.environ["ROOT"], "benchmarks", "design-measurements.md")
if os.path.exists(design_path):
    with open(design_path) as f:
        w(f.read().rstrip("\n"))
    w("")

with open(out_path, "w") as f:
    f.write("\n".join(md))
PY
echo "bench-report: wrote $(rel "$OUT")" >&2
