#!/usr/bin/env python3
"""Print criterion's mean estimates for a group prefix, with ratios to a reference id.
Times are per element where the group declares a throughput in elements.
Usage: python3 benches/ratios.py GROUP_PREFIX [REFERENCE=sh3]"""
import json, os, sys
prefix = sys.argv[1]
ref = sys.argv[2] if len(sys.argv) > 2 else "sh3"
root = "target/criterion"
for group in sorted(os.listdir(root)):
    if not group.startswith(prefix):
        continue
    rows = {}
    for bid in os.listdir(os.path.join(root, group)):
        p = os.path.join(root, group, bid, "new", "estimates.json")
        if os.path.exists(p):
            ns = json.load(open(p))["mean"]["point_estimate"]
            # Per element where the group declares a throughput in elements.
            meta = json.load(open(os.path.join(root, group, bid, "new", "benchmark.json")))
            n = (meta.get("throughput") or {}).get("Elements")
            rows[bid] = ns / n if n else ns
    print(f"\n{group}")
    r = rows.get(ref)
    for bid, ns in sorted(rows.items(), key=lambda kv: kv[1]):
        ratio = f"{ns / r:.2f}x {ref}" if r else ""
        print(f"  {bid:<14} {ns:14.3f} ns  {ratio}")
