#!/usr/bin/env python3
"""Who walked into whom: classifies every contact onset of a tournament's entrants.

Usage: contact_onsets.py RESULTS_DIR DATA_DIR

Reads RESULTS_DIR/results.jsonl (a tournament run with `replays = "entrants"`), each entrant's
replay, and the ghosts of the room its scenario ran in (DATA_DIR/rooms/<room>/, the room named
by the scenario label). A contact onset is a tick where the entrant and a ghost are closer than
the sum of their radii and were not on the tick before. At the onset, the closing speed (px/tick)
is split into the entrant's share (its own velocity along the line to the ghost) and the ghost's;
the contact is "the entrant's" when its share is larger, else "the ghost's", and "standing" when
the entrant was not moving at all (|v_p| < 0.05 px/tick).
"""

import glob
import json
import math
import os
import sys
from collections import defaultdict


def load(path):
    with open(path) as f:
        return json.load(f)


def track(rec):
    start = rec["start_tick"]
    # A frame is [x, y, θ] or [x, y, θ, v_p, v_r] when an action led to it.
    frames = rec["frames"]
    return {start + i: (f[0], f[1], f[2], f[3] if len(f) > 3 else 0.0) for i, f in enumerate(frames)}, rec["agent"]["radius"]


def velocity(tr, t):
    """Displacement from tick t-1 to t (zero when either is missing)."""
    if t in tr and t - 1 in tr:
        return tr[t][0] - tr[t - 1][0], tr[t][1] - tr[t - 1][1]
    return 0.0, 0.0


def main(results_dir, data_dir):
    rooms = {}
    tally = defaultdict(lambda: defaultdict(int))
    for line in open(os.path.join(results_dir, "results.jsonl")):
        ep = json.loads(line)
        room = ep.get("scenario")
        if room not in rooms:
            files = sorted(glob.glob(os.path.join(data_dir, "rooms", room, "*.json")))
            rooms[room] = [track(load(f)) for f in files]
        ghosts = rooms[room]
        for e in ep["entrants"]:
            if not e.get("replay"):
                continue
            me, r = track(load(os.path.join(results_dir, e["replay"])))
            t_of = tally[e["entrant"]]
            t_of["episodes"] += 1
            touching = set()
            for t in sorted(me):
                now = set()
                for gi, (g, gr) in enumerate(ghosts):
                    if t not in g:
                        continue
                    dx, dy = g[t][0] - me[t][0], g[t][1] - me[t][1]
                    d = math.hypot(dx, dy)
                    if d < r + gr:
                        now.add(gi)
                        if gi in touching or d < 1e-9:
                            continue
                        ux, uy = dx / d, dy / d
                        mvx, mvy = velocity(me, t)
                        gvx, gvy = velocity(g, t)
                        mine = mvx * ux + mvy * uy  # entrant moving towards the ghost
                        theirs = -(gvx * ux + gvy * uy)  # ghost moving towards the entrant
                        t_of["onsets"] += 1
                        if abs(me[t][3]) < 0.05:
                            t_of["standing"] += 1
                        elif mine > theirs:
                            t_of["entrant's"] += 1
                        else:
                            t_of["ghost's"] += 1
                touching = now
    for name, t in sorted(tally.items()):
        mine, theirs = t["entrant's"], t["ghost's"]
        print(
            f"{name}: {t['episodes']} episodes, {t['onsets']} contact onsets: {mine} the entrant's, "
            f"{theirs} the ghost's, {t['standing']} while the entrant stood still"
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
