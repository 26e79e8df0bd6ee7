#!/usr/bin/env bash
# File-to-file `convert` sh3 -> ad-rbf of a PPVOL volume against `cp` of the same input,
# alternating the commands; prints every round, the median ratios and convert's peak RSS.
# `convert` flushes its output to disk before renaming it into place (fsync), `cp` does
# not, so the rounds also time `cp` followed by an fsync of the copy (dd conv=fsync).
#   bash benches/convert_vs_cp.sh NX NY NZ [PAIRS]      (default 1024 1024 1, 7 pairs)
set -euo pipefail
cd "$(dirname "$0")/.."
nx=${1:-1024} ny=${2:-1024} nz=${3:-1} pairs=${4:-7}
cargo build --release --quiet --bin probepack --example make_volume
bin=${CARGO_TARGET_DIR:-target}/release
d=$(mktemp -d "${TMPDIR:-/tmp}/probepack-bench.XXXXXX")
trap 'rm -rf "$d"' EXIT
"$bin/examples/make_volume" "$nx" "$ny" "$nz" "$d/in.ppvol"
echo "input: $(stat -c %s "$d/in.ppvol") bytes, ${nx}x${ny}x${nz} sh3 probes"
now() { date +%s.%N; }
ratios=() sratios=()
for i in $(seq "$pairs"); do
  t0=$(now); cp "$d/in.ppvol" "$d/copy.ppvol"; t1=$(now)
  /usr/bin/time -f %M -o "$d/rss" "$bin/probepack" convert "$d/in.ppvol" --to ad-rbf -o "$d/out.ppvol" -q 2>/dev/null
  t2=$(now)
  rm -f "$d/copy.ppvol"
  dd if="$d/in.ppvol" of="$d/copy.ppvol" bs=1M conv=fsync status=none; t3=$(now)
  rm -f "$d/copy.ppvol" "$d/out.ppvol"
  ratios+=("$(awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {print (c - b) / (b - a)}')")
  sratios+=("$(awk -v b="$t1" -v c="$t2" -v e="$t3" 'BEGIN {print (c - b) / (e - c)}')")
  awk -v i="$i" -v a="$t0" -v b="$t1" -v c="$t2" -v e="$t3" -v m="$(cat "$d/rss")" 'BEGIN {
    printf "round %d: cp %.3f s, convert %.3f s, cp+fsync %.3f s; convert/cp %.2f, convert/(cp+fsync) %.2f; convert peak RSS %d MB\n",
      i, b - a, c - b, e - c, (c - b) / (b - a), (c - b) / (e - c), m / 1024 }'
done
med() { sort -g | awk '{a[NR]=$1} END {printf "%.2f", a[int((NR+1)/2)]}'; }
echo "median convert/cp $(printf '%s\n' "${ratios[@]}" | med), convert/(cp+fsync) $(printf '%s\n' "${sratios[@]}" | med) over $pairs rounds"
