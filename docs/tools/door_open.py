#!/usr/bin/env python3
"""While a robot waits at three_rooms' west passage, was there any way through it at all?

docs/RESULTS.md, issue 15's eighth round. For every 6th tick at which the robot of a tournament
replay stands on the west room's side of the west passage (200 < x < 330, 230 < y < 292) and has
moved less than 6 px in the last 6 ticks, the ghosts of the replayed room are frozen where they
are, and a 2 px grid asks whether a 10 px disc keeping MARGIN px from all of them (and off the
walls) can get from y <= 262 to y >= 330. "Open 0.5 s" means it still can 10, 20 and 30 ticks
later with the ghosts where they will be then: a door the robot could have used. The walls are
three_rooms' (scenarios/maps/three_rooms.toml); other maps need other constants.

usage: door_open.py OUT LABEL MARGIN ROOMS
  OUT     a tournament's --out directory, run with replays of the entrants
  LABEL   the entrant's label as in its replay directories (spaces and commas as `_`)
  MARGIN  px beyond contact (1.5: the social preset's separation from someone standing)
  ROOMS   the data directory's rooms/ folder, holding the ghost recordings
"""

import collections
import glob
import json
import math
import sys

WALLS = [(0, 290, 240, 20), (360, 290, 240, 20), (290, 0, 20, 310)]  # x, y, width, height
STEP = 2
RADIUS = 10.0


def wall_distance(x, y):
    d = math.inf
    for wx, wy, w, h in WALLS:
        dx = max(wx - x, 0.0, x - (wx + w))
        dy = max(wy - y, 0.0, y - (wy + h))
        d = min(d, math.hypot(dx, dy))
    return d


FREE = {
    (x, y)
    for x in range(190, 302, STEP)
    for y in range(240, 352, STEP)
    if wall_distance(x, y) >= RADIUS
}


def door_open(ghosts, margin):
    near = [g for g in ghosts if 170 < g[0] < 330 and 220 < g[1] < 372]
    r2 = (2 * RADIUS + margin) ** 2
    free = {c for c in FREE if all((c[0] - g[0]) ** 2 + (c[1] - g[1]) ** 2 >= r2 for g in near)}
    start = [c for c in free if c[1] <= 262]
    seen = set(start)
    queue = collections.deque(start)
    while queue:
        x, y = queue.popleft()
        if y >= 330:
            return True
        for n in ((x + STEP, y), (x - STEP, y), (x, y + STEP), (x, y - STEP)):
            if n in free and n not in seen:
                seen.add(n)
                queue.append(n)
    return False


def main():
    out, label, margin, rooms = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
    recordings = {}
    total = collections.Counter()
    crossings = 0
    for d in sorted(glob.glob(f"{out}/replays/rooms/*.{label}.*")):
        room = d.split("/")[-1].split(".")[0]
        robot = glob.glob(d + "/*robot.json")
        if not robot:
            continue
        crossings += 1
        frames = json.load(open(robot[0]))["frames"]
        if room not in recordings:
            recordings[room] = [
                (r["start_tick"], r["frames"])
                for r in (json.load(open(f)) for f in sorted(glob.glob(f"{rooms}/{room}/*.json")))
            ]

        def ghosts_at(t):
            return [
                fr[t - start][:2]
                for start, fr in recordings[room]
                if 0 <= t - start < len(fr) and fr[t - start] is not None
            ]

        for t in range(6, len(frames), 6):
            x, y = frames[t][:2]
            if not (200 < x < 330 and 230 < y < 292) or math.dist(frames[t][:2], frames[t - 6][:2]) > 6:
                continue
            if not door_open(ghosts_at(t), margin):
                total["closed"] += 1
            elif all(door_open(ghosts_at(t + u), margin) for u in (10, 20, 30)):
                total["open 0.5 s"] += 1
            else:
                total["open, closing"] += 1
    print(f"{crossings} crossings of `{label}`, margin {margin} px; seconds waiting by the west passage per crossing:")
    for k in ("closed", "open, closing", "open 0.5 s"):
        print(f"  {k:14s} {total[k] * 6 / 60 / max(crossings, 1):.2f}")


if __name__ == "__main__":
    main()
