#!/usr/bin/env bash
# Entrypoint of the CDKF-Track image (docker/Dockerfile); also runs from a checkout with
# CDKF_PREFIX=build (binaries in build/bin), which is how CI tests it.
#
#   server [cdkf-server options]   the service (database $CDKF_DB, Cyclone on loopback)
#   evaluate --labels DIR --seqmap FILE --det NAME=DIR ... --out DIR [--preset P]
#            [gate options]        track a data set, evaluate it and gate it (cdkf track + cdkf gate)
#   cdkf ARGS | eval | gate | track | submit | runs | summary | compare | tracks | export |
#   report | simulate | dataset-stats | status   the client's commands
#   help
set -euo pipefail
PREFIX="${CDKF_PREFIX:-/opt/cdkf}"
BIN="$PREFIX/bin"
if [ -z "${CYCLONEDDS_URI:-}" ] && [ -f "$PREFIX/share/cdkf/cyclonedds-loopback.xml" ]; then
  export CYCLONEDDS_URI="file://$(cd "$PREFIX/share/cdkf" && pwd)/cyclonedds-loopback.xml"
fi

usage() { sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; }

cmd="${1:-help}"
[ $# -gt 0 ] && shift
case "$cmd" in
  server)
    db="${CDKF_DB:-cdkf.sqlite}"
    mkdir -p "$(dirname "$db")"
    exec "$BIN/cdkf-server" --db "$db" "$@" ;;
  evaluate)
    # Split the options: the data set's go to cdkf track, the rest to cdkf gate.
    track=() gate=() out="" labels="" seqmap=""
    while [ $# -gt 0 ]; do
      case "$1" in
        --det|--preset|--config) track+=("$1" "$2"); shift 2 ;;
        --seqmap) seqmap="$2"; shift 2 ;;
        --labels) labels="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        *) gate+=("$1"); shift ;;
      esac
    done
    if [ -z "$out" ] || [ -z "$labels" ] || [ -z "$seqmap" ]; then
      echo "cdkf-entrypoint evaluate: --out, --labels and --seqmap are required" >&2
      exit 2
    fi
    mkdir -p "$out"
    "$BIN/cdkf" track "${track[@]}" --seqmap "$seqmap" --out "$out/results"
    exec "$BIN/cdkf" gate --labels "$labels" --seqmap "$seqmap" --results "$out/results" "${gate[@]}" ;;
  cdkf) exec "$BIN/cdkf" "$@" ;;
  eval|gate|track|submit|runs|summary|compare|tracks|export|report|simulate|dataset-stats|status)
    exec "$BIN/cdkf" "$cmd" "$@" ;;
  help|-h|--help) usage ;;
  *)
    echo "cdkf-entrypoint: unknown command '$cmd'" >&2
    usage >&2
    exit 2 ;;
esac
