#!/usr/bin/env bash
# Two builds of `probepack convert IN --to ad-rbf` against each other and against `cp` of
# the input, in alternating rounds (cp, then the two builds, their order swapped every
# round); checks the two outputs are identical and prints every round and the medians.
#   bash benches/convert_ab.sh IN.ppvol OLD_BINARY NEW_BINARY [ROUNDS]   (default 7)
set -euo pipefail
in=$1 old=$2 new=$3 rounds=${4:-7}
d=$(mktemp -d "${TMPDIR:-/tmp}/probepack-ab.XXXXXX")
trap 'rm -rf "$d"' EXIT
now() { date +%s.%N; }
for i in $(seq "$rounds"); do
  a=$(now); cp "$in" "$d/copy.ppvol"; b=$(now); rm -f "$d/copy.ppvol"
  if (( i % 2 )); then first=$old second=$new; else first=$new second=$old; fi
  "$first" convert "$in" --to ad-rbf -o "$d/1.ppvol" -q; c=$(now)
  "$second" convert "$in" --to ad-rbf -o "$d/2.ppvol" -q; e=$(now)
  cmp "$d/1.ppvol" "$d/2.ppvol"
  rm -f "$d/1.ppvol" "$d/2.ppvol"
  if (( i % 2 )); then to=$(awk -v x="$b" -v y="$c" 'BEGIN{print y-x}') tn=$(awk -v x="$c" -v y="$e" 'BEGIN{print y-x}')
  else tn=$(awk -v x="$b" -v y="$c" 'BEGIN{print y-x}') to=$(awk -v x="$c" -v y="$e" 'BEGIN{print y-x}'); fi
  tc=$(awk -v x="$a" -v y="$b" 'BEGIN{print y-x}')
  echo "$tc $to $tn" >> "$d/t"
  printf "round %d: cp %.3f s, old %.3f s, new %.3f s; load %s\n" "$i" "$tc" "$to" "$tn" "$(cut -d' ' -f1 /proc/loadavg)"
done
med() { sort -g | awk '{a[NR]=$1} END {printf "%.3f", a[int((NR+1)/2)]}'; }
echo "median cp $(cut -d' ' -f1 "$d/t" | med) s, old $(cut -d' ' -f2 "$d/t" | med) s, new $(cut -d' ' -f3 "$d/t" | med) s"
echo "median ratio old/cp $(awk '{print $2/$1}' "$d/t" | med), new/cp $(awk '{print $3/$1}' "$d/t" | med), new/old $(awk '{print $3/$2}' "$d/t" | med)"
