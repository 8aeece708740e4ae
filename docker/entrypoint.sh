#!/usr/bin/env bash
# Entrypoint of the CDKF-Track image (docker/Dockerfile); also runs from a checkout with
# CDKF_PREFIX=build (binaries in build/bin), which is how CI tests it. `help` prints its usage.
set -euo pipefail
PREFIX="${CDKF_PREFIX:-/opt/cdkf}"
BIN="$PREFIX/bin"

usage() {
  cat <<'USAGE'
cdkf-entrypoint COMMAND [ARGS]

  server [cdkf-server options]   the service: database $CDKF_DB (a volume at /var/lib/cdkf in the
                                 image), Cyclone DDS on loopback, partition $CDKF_PARTITION (the
                                 clients' default too) unless --partition is given
  evaluate --det NAME=DIR ... --labels DIR --seqmap FILE --out DIR [track options] [gate options]
                                 track a data set (cdkf track: --det --preset --config --mode
                                 --max-boxes), then gate it (cdkf gate: --require --require-file
                                 --baseline --max-drop --max-increase --allow-mismatch --protocol
                                 --iou --class --fixed --junit --json); the gate's options are
                                 checked before tracking. Exit 0 pass, 1 a check failed, 2 bad
                                 usage or input.
  cdkf ARGS                      any cdkf command
  eval | gate | track | submit | runs | summary | show | compare | tracks | export | tag |
  delete | report | simulate | dataset-stats | status | abort | sweep ARGS
                                 that cdkf command
  help                           this text
USAGE
}

# The value of option $1, or exit 2 naming it when there is none.
need_value() {
  if [ "$2" -lt 2 ]; then
    echo "cdkf-entrypoint evaluate: $1 needs a value" >&2
    exit 2
  fi
}

cmd="${1:-help}"
[ $# -gt 0 ] && shift
case "$cmd" in
  server)
    db="${CDKF_DB:-cdkf.sqlite}"
    mkdir -p "$(dirname "$db")"
    # $CDKF_PARTITION is the partition of the clients too (the HEALTHCHECK's cdkf status).
    part=()
    case " $* " in *" --partition "*|*" --partition="*) ;; *)
      [ -n "${CDKF_PARTITION:-}" ] && part=(--partition "$CDKF_PARTITION") ;;
    esac
    exec "$BIN/cdkf-server" --db "$db" "${part[@]}" "$@" ;;
  evaluate)
    # Split the options: the data set's and the tracker's go to cdkf track, the gate's to cdkf
    # gate; anything else is an error before anything runs.
    track=() gate=() out="" labels="" seqmap=""
    while [ $# -gt 0 ]; do
      case "$1" in
        --det|--preset|--config|--mode|--max-boxes)
          need_value "$1" $#; track+=("$1" "$2"); shift 2 ;;
        --seqmap) need_value "$1" $#; seqmap="$2"; shift 2 ;;
        --labels) need_value "$1" $#; labels="$2"; shift 2 ;;
        --out) need_value "$1" $#; out="$2"; shift 2 ;;
        --require|--require-file|--baseline|--max-drop|--max-increase|--protocol|--iou|--class|--junit)
          need_value "$1" $#; gate+=("$1" "$2"); shift 2 ;;
        --fixed|--allow-mismatch) gate+=("$1"); shift ;;
        --json)  # a file, or alone: the report on stdout
          if [ $# -ge 2 ] && [ "${2#--}" = "$2" ]; then gate+=("$1" "$2"); shift 2;
          else gate+=("$1"); shift; fi ;;
        *)
          echo "cdkf-entrypoint evaluate: unknown option '$1' (cdkf-entrypoint help lists them)" >&2
          exit 2 ;;
      esac
    done
    if [ -z "$out" ] || [ -z "$labels" ] || [ -z "$seqmap" ]; then
      echo "cdkf-entrypoint evaluate: --out, --labels and --seqmap are required" >&2
      exit 2
    fi
    # The gate's inputs (requirements, baseline) before the tracking, which takes a while.
    "$BIN/cdkf" gate --check --labels "$labels" --seqmap "$seqmap" "${gate[@]}" > /dev/null || exit 2
    mkdir -p "$out"
    "$BIN/cdkf" track "${track[@]}" --seqmap "$seqmap" --out "$out/results" || exit 2
    exec "$BIN/cdkf" gate --labels "$labels" --seqmap "$seqmap" --results "$out/results" "${gate[@]}" ;;
  cdkf) exec "$BIN/cdkf" "$@" ;;
  eval|gate|track|submit|runs|summary|show|compare|tracks|export|tag|delete|report|simulate|dataset-stats|status|abort|sweep)
    exec "$BIN/cdkf" "$cmd" "$@" ;;
  help|-h|--help) usage ;;
  *)
    echo "cdkf-entrypoint: unknown command '$cmd' (cdkf-entrypoint help lists them)" >&2
    exit 2 ;;
esac
