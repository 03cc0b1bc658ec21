"""Forecast error of constant velocity against the route forecast on recorded gem-goers.

    python3 docs/tools/route_forecast_error.py DATA_DIR ROOM_GLOB [ROOM_GLOB ...]

For every recording in the rooms whose goal is a gem, every 10th tick with 60 recorded ticks
after it: the distance between each forecast and the recorded position, averaged over +6, +12,
... +60 ticks ("mean") and at +60 ("at 1 s"), over all samples and over those within 80 px of
the west passage's mouth ("door"). Both forecasts start from the recorded pose and action.

The route forecast is sds-planning's `RouteForecast` (agents/planning/src/route_forecast.rs),
re-implemented here for the three rooms: the same unicycle tick (move along the old heading,
then turn), walls grown by radius + 3 px, pure pursuit of the point 40 px along the shortest
route, wanted turn rate 0.05 deg/tick per degree of heading error, its change at most 0.05 a tick,
standing at the route's end. Only the standard library is used.
"""
import glob, heapq, json, math, sys

WALLS = [(0, 290, 240, 20), (360, 290, 240, 20), (290, 0, 20, 310)]
GEMS = {"green-gem": (150, 500), "blue-gem": (70, 220), "red-gem": (520, 80)}
GROWN = [(x - 13.0, y - 13.0, x + w + 13.0, y + h + 13.0) for x, y, w, h in WALLS]
LOOKAHEAD, GAIN, ACCEL, LIMIT = 40.0, 0.05, 0.05, 2.0
DOOR = (265.0, 300.0)


def blocks(a, b, r):
    """Whether segment a-b passes through the open rectangle r (Liang-Barsky)."""
    x0, y0, x1, y1 = r
    dx, dy = b[0] - a[0], b[1] - a[1]
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, a[0] - x0), (dx, x1 - a[0]), (-dy, a[1] - y0), (dy, y1 - a[1])):
        if abs(p) < 1e-12:
            if q <= 1e-9:
                return False
        else:
            t = q / p
            if p < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    return t1 - t0 > 1e-6


def free(a, b):
    return not any(blocks(a, b, r) for r in GROWN)


CORNERS = [c for x0, y0, x1, y1 in GROWN
           for c in ((x0 - 1e-2, y0 - 1e-2), (x1 + 1e-2, y0 - 1e-2), (x0 - 1e-2, y1 + 1e-2), (x1 + 1e-2, y1 + 1e-2))
           if 0 <= c[0] <= 600 and 0 <= c[1] <= 600]


def field(goal):
    dist, nxt, heap, done = {}, {}, [], set()
    for i, c in enumerate(CORNERS):
        if free(c, goal):
            dist[i], nxt[i] = math.dist(c, goal), None
            heapq.heappush(heap, (dist[i], i))
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        for j, c in enumerate(CORNERS):
            if j not in done and free(CORNERS[i], c) and d + math.dist(CORNERS[i], c) < dist.get(j, math.inf):
                dist[j], nxt[j] = d + math.dist(CORNERS[i], c), i
                heapq.heappush(heap, (dist[j], j))
    return dist, nxt


FIELDS = {g: field(p) for g, p in GEMS.items()}


def route(p, goal):
    if free(p, GEMS[goal]):
        return [GEMS[goal]]
    dist, nxt = FIELDS[goal]
    best = min(((math.dist(p, CORNERS[i]) + d, i) for i, d in dist.items() if free(p, CORNERS[i])), default=None)
    if best is None:
        return None
    out, i = [], best[1]
    while i is not None:
        out.append(CORNERS[i])
        i = nxt[i]
    return out + [GEMS[goal]]


def wrap(a):
    return (a + 180.0) % 360.0 - 180.0


def step(x, y, th, v, w):
    return x + v * math.cos(math.radians(th)), y + v * math.sin(math.radians(th)), wrap(th + w)


def constant_velocity(f, n):
    x, y, th, v, w = f[:5]
    out = []
    for _ in range(n):
        x, y, th = step(x, y, th, v, w)
        out.append((x, y))
    return out


def pursuit(f, pts, n):
    x, y, th, v, w = f[:5]
    line = [(x, y)] + pts
    arc = [0.0]
    for a, b in zip(line, line[1:]):
        arc.append(arc[-1] + math.dist(a, b))
    seg, out = 0, []
    for _ in range(n):
        best = None
        for i in range(seg, len(line) - 1):
            (ax, ay), (bx, by) = line[i], line[i + 1]
            dx, dy = bx - ax, by - ay
            l2 = dx * dx + dy * dy
            t = max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / l2)) if l2 > 0 else 0.0
            d = math.dist((ax + dx * t, ay + dy * t), (x, y))
            if best is None or d < best[0]:
                best = (d, arc[i] + t * math.sqrt(l2), i)
        seg, s = best[2], best[1]
        vn = 0.0 if s >= arc[-1] else v
        target = s + LOOKAHEAD
        aim = line[-1]
        for i in range(len(line) - 1):
            if arc[i + 1] >= target:
                l = arc[i + 1] - arc[i]
                t = max(0.0, min(1.0, (target - arc[i]) / l)) if l > 0 else 0.0
                aim = (line[i][0] + (line[i + 1][0] - line[i][0]) * t, line[i][1] + (line[i + 1][1] - line[i][1]) * t)
                break
        want = 0.0
        if math.dist(aim, (x, y)) > 1e-9:
            want = max(-LIMIT, min(LIMIT, GAIN * wrap(math.degrees(math.atan2(aim[1] - y, aim[0] - x)) - th)))
        w = max(-LIMIT, min(LIMIT, w + max(-ACCEL, min(ACCEL, want - w))))
        x, y, th = step(x, y, th, vn, w)
        out.append((x, y))
    return out


def main():
    data, globs = sys.argv[1], sys.argv[2:]
    ks = list(range(5, 60, 6))
    for pattern in globs:
        sums = {}
        for path in sorted(glob.glob(f"{data}/rooms/{pattern}/*.json")):
            rec = json.load(open(path))
            goal = rec["agent"]["goal"]["kind"]
            if goal not in GEMS:
                continue
            frames = [f for f in rec["frames"] if len(f) >= 5]
            for i in range(0, len(frames) - 60, 10):
                p = (frames[i][0], frames[i][1])
                pts = route(p, goal) if frames[i][3] > 0 else None
                truth = [(f[0], f[1]) for f in frames[i + 1:i + 61]]
                cv = constant_velocity(frames[i], 60)
                rt = pursuit(frames[i], pts, 60) if pts else cv
                for key in ("all", "door") if math.dist(p, DOOR) < 80 else ("all",):
                    s = sums.setdefault(key, [0, 0.0, 0.0, 0.0, 0.0])
                    s[0] += 1
                    s[1] += sum(math.dist(cv[k], truth[k]) for k in ks) / len(ks)
                    s[2] += sum(math.dist(rt[k], truth[k]) for k in ks) / len(ks)
                    s[3] += math.dist(cv[59], truth[59])
                    s[4] += math.dist(rt[59], truth[59])
        for key, (n, mc, mr, ec, er) in sorted(sums.items()):
            print(f"{pattern:12} {key:4} samples {n:6}  mean: cv {mc / n:5.2f} route {mr / n:5.2f}  "
                  f"at 1 s: cv {ec / n:5.1f} route {er / n:5.1f}")


if __name__ == "__main__":
    main()
