#!/usr/bin/env python3
"""Do slowed walkers go again when the way ahead clears? (docs/RESULTS.md, "Twentieth round")

Reads every recording of the named rooms under DATA_DIR/rooms/ and counts, at every tick where a
recorded walker is slower than 0.5 px/tick having walked faster than 1.2 px/tick within the last
second, whether it is faster than 1.0 px/tick again within the next half-second, split by whether
another recorded walker is in its way (within 50 px centre to centre and within 60 degrees of its
heading): now, and by the others' true positions at every 5th tick of the next half-second.

    python3 docs/tools/slowed_walkers.py DATA_DIR ROOM [ROOM ...]
"""
import glob
import json
import math
import sys

SLOW, WALKED, AGAIN = 0.5, 1.2, 1.0
BEFORE, AFTER = 60, 30
REACH, CONE = 50.0, 0.5  # px, cos 60 degrees


def load(data_dir, room):
    walkers = []
    for path in sorted(glob.glob(f"{data_dir}/rooms/{room}/*.json")):
        rec = json.load(open(path))
        # The last frame of a recording carries a pose and no action.
        frames = [f if len(f) == 5 else list(f) + [0.0, 0.0] for f in rec["frames"]]
        walkers.append((rec["start_tick"], frames, rec["agent"]["goal"]["kind"]))
    if not walkers:
        sys.exit(f"slowed_walkers: no recordings in {data_dir}/rooms/{room}")
    return walkers


def blocked(walkers, me, tick, x, y, hx, hy):
    for j, (start, frames, _) in enumerate(walkers):
        k = tick - start
        if j == me or not 0 <= k < len(frames):
            continue
        dx, dy = frames[k][0] - x, frames[k][1] - y
        d = math.hypot(dx, dy)
        if d < REACH and dx * hx + dy * hy > CONE * d:
            return True
    return False


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    counts = {}
    for room in sys.argv[2:]:
        walkers = load(sys.argv[1], room)
        for i, (start, frames, goal) in enumerate(walkers):
            for k in range(BEFORE, len(frames) - AFTER):
                if frames[k][3] >= SLOW or max(f[3] for f in frames[k - BEFORE : k]) < WALKED:
                    continue
                again = max(f[3] for f in frames[k + 1 : k + AFTER + 1]) > AGAIN
                x, y, theta = frames[k][0], frames[k][1], math.radians(frames[k][2])
                hx, hy = math.cos(theta), math.sin(theta)
                now = blocked(walkers, i, start + k, x, y, hx, hy)
                throughout = all(
                    blocked(walkers, i, start + k + d, x, y, hx, hy) for d in range(0, AFTER + 1, 5)
                )
                kind = "gem-goers" if goal.endswith("-gem") else "others"
                for key in [
                    ("now", "blocked" if now else "clear", "all"),
                    ("now", "blocked" if now else "clear", kind),
                    ("true future", "blocked throughout" if throughout else "clear at some tick", "all"),
                ]:
                    n, r = counts.get(key, (0, 0))
                    counts[key] = (n + 1, r + again)
    print("when\tway\twalkers\tticks\tgo again")
    for (when, way, who), (n, r) in sorted(counts.items()):
        print(f"{when}\t{way}\t{who}\t{n}\t{r} ({r / n:.0%})")


if __name__ == "__main__":
    main()
