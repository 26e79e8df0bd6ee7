#!/usr/bin/env bash
# File-to-file `convert` sh3 -> ad-rbf of a PPVOL volume against `cp` of the same input,
# alternating the two commands; prints every pair, the median ratio and convert's peak RSS.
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
ratios=()
for i in $(seq "$pairs"); do
  t0=$(now); cp "$d/in.ppvol" "$d/copy.ppvol"; t1=$(now)
  /usr/bin/time -f %M -o "$d/rss" "$bin/probepack" convert "$d/in.ppvol" --to ad-rbf -o "$d/out.ppvol" -q >/dev/null
  t2=$(now)
  rm -f "$d/copy.ppvol"
  r=$(awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {print (c - b) / (b - a)}')
  ratios+=("$r")
  awk -v i="$i" -v a="$t0" -v b="$t1" -v c="$t2" -v m="$(cat "$d/rss")" 'BEGIN {
    printf "pair %d: cp %.3f s, convert %.3f s, ratio %.2f, convert peak RSS %d MB\n",
      i, b - a, c - b, (c - b) / (b - a), m / 1024 }' 
done
printf '%s\n' "${ratios[@]}" | sort -g | awk '{a[NR]=$1} END {printf "median ratio convert/cp: %.2f over %d pairs\n", a[int((NR+1)/2)], NR}'
