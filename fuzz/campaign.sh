#!/usr/bin/env bash
# One AFL++ campaign per reader, one afl-fuzz process at a time, at the lowest priority:
#   bash fuzz/campaign.sh SECONDS [READER...]      (default: every reader)
# Run from the repository root after `cd fuzz && cargo afl build --release`. Limits:
# -t 1000 (an input running over 1 s is a hang); allocations over 256 MB live abort
# the target (its global allocator's cap: a crash). Each run appends
# `reader seconds execs_done saved_crashes saved_hangs` from afl's fuzzer_stats to
# fuzz/execs.tsv (the totals in fuzz/README.md are sums over that file) and copies
# crashes and hangs to fuzz/findings/READER/ for minimising (afl-tmin) into fuzz/crashes/.
set -euo pipefail
secs=${1:?usage: campaign.sh SECONDS [READER...]}
shift
cd "$(dirname "$0")"
bin=target/release/readers
readers=("$@")
if [ ${#readers[@]} -eq 0 ]; then
  mapfile -t readers < <(PROBEPACK_FUZZ_LIST=1 "$bin")
fi
export AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1
export AFL_NO_AFFINITY=1
# The instrumented map is larger than the default 64 KiB (AFL_DUMP_MAP_SIZE=1 prints it).
export AFL_MAP_SIZE=${AFL_MAP_SIZE:-$(AFL_DUMP_MAP_SIZE=1 "$bin")}
for r in "${readers[@]}"; do
  seeds=$(mktemp -d)
  # The reader's own corpus entries; the detectors get every entry.
  for f in corpus/readers/*; do
    case "$r" in
      detect | detect-json) cp "$f" "$seeds/" ;;
      *) [ "$(PROBEPACK_FUZZ_SELECTOR_OF="$f" "$bin")" = "$r" ] && cp "$f" "$seeds/" ;;
    esac
  done
  [ "$r" = ppvol-stream-header ] && cp corpus/readers/native-bin*.seed "$seeds/"
  out=findings/$r
  mkdir -p findings
  rm -rf "$out.run"
  PROBEPACK_FUZZ_READER=$r nice -n 19 cargo afl fuzz -i "$seeds" -o "$out.run" \
    -t 1000 -V "$secs" "$bin" >"$out.log" 2>&1 || true
  st=$out.run/default/fuzzer_stats
  if [ -f "$st" ]; then
    get() { awk -F' *: *' -v k="$1" '$1 == k { print $2 }' "$st"; }
    printf '%s\t%s\t%s\t%s\t%s\n' "$r" "$(get run_time)" "$(get execs_done)" \
      "$(get saved_crashes)" "$(get saved_hangs)" | tee -a execs.tsv
    mkdir -p "$out"
    cp -r "$out.run/default/crashes" "$out.run/default/hangs" "$out.run/default/queue" "$out/" 2>/dev/null || true
  else
    echo "$r: no fuzzer_stats (see $out.log)" >&2
  fi
  rm -rf "$seeds" "$out.run"
done
