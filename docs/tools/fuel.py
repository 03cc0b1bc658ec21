"""Per-act fuel of a tournament's recordings, by agent kind (docs/BENCHMARKS.md, "Fuel per act").

Usage: python3 docs/tools/fuel.py <tournament out dir>   (the tournament needs replays = "all")
"""
import glob
import json
import sys

acts = {}
for f in glob.glob(sys.argv[1] + "/replays/rooms/*/*.json"):
    rec = json.load(open(f))
    acts.setdefault(rec["agent"]["kind"], []).extend(x for x in rec["fuel"] if x is not None)
for kind, fuel in sorted(acts.items()):
    fuel.sort()
    n = len(fuel)
    print(f"{kind}: {n} acts, median {fuel[n // 2]}, p99 {fuel[int(n * 0.99)]}, max {fuel[-1]}")
