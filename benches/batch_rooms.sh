#!/usr/bin/env bash
# `probepack batch` over N copies of the bundled room (convert to ad-rbf): the first run
# converts them all, the second (nothing changed) should only hash and skip.
#   bash benches/batch_rooms.sh [N]      (default 100)
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-100}
cargo build --release --quiet --bin probepack
bin=$(realpath "${CARGO_TARGET_DIR:-target}/release/probepack")
d=$(mktemp -d "${TMPDIR:-/tmp}/probepack-batch.XXXXXX")
trap 'rm -rf "$d"' EXIT
{
  echo '{"jobs": ['
  for i in $(seq "$n"); do
    mkdir -p "$d/rooms/$i"
    cp fixtures/room/room.json fixtures/room/room_sh3.f32 fixtures/room/room_validity.u8 "$d/rooms/$i/"
    sep=$([ "$i" -lt "$n" ] && echo , || true)
    echo "{\"name\": \"room$i\", \"command\": \"convert\", \"input\": \"rooms/$i/room.json\", \"output\": \"out/room$i.ppvol\", \"args\": [\"--to\", \"ad-rbf\"]}$sep"
  done
  echo ']}'
} > "$d/jobs.json"
for run in first second; do
  t0=$(date +%s.%N)
  "$bin" batch "$d/jobs.json" -q | tail -1
  t1=$(date +%s.%N)
  awk -v r="$run" -v a="$t0" -v b="$t1" 'BEGIN {printf "%s run: %.3f s\n", r, b - a}'
done
