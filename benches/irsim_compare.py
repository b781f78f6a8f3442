#!/usr/bin/env python3
"""ir-sim vs orion-sim: real-time factor on the same warehouse, side by side.

Builds one scene for both simulators and prints, for each robot count, the real-time factor
(simulated seconds / CPU seconds) of each and their ratio:

* the warehouse: a world TOML (default ``worlds/warehouse_70x60.toml``) read with ``tomllib``
  and expanded as ``src/world/file.rs`` does: ``[[shelves]]``, ``[[shelf_rows]]`` (centre of
  unit k = ``origin + k * step``, yaw from the row), ``[[obstacles]]``, and, with
  ``walls = true``, the four 0.2 m walls just outside ``[bounds]`` (``World::wall_rects``).
  Every rectangle becomes a static ir-sim rectangle obstacle;
* the robots: the diff-drive footprint, top speed, acceleration and LiDAR of a URDF (default
  ``robots/amr.urdf``): box footprint, 720 beams, 20 m, 360 degrees, one sweep per 0.1 s
  ir-sim step (10 Hz);
* the placements: robots start on free points of the 4 m lattice, chosen as
  ``orion-sim bench loop`` chooses them (same lattice, same clearance test, seeded shuffle;
  the Rust RNG is not reproduced, so the points are the same kind, not the same ones), and
  drive with ir-sim's ``dash`` behaviour through the lattice waypoints of a shortest path to
  their target.

orion-sim is measured by its own ``bench loop`` (full physics-mode loop: LiDAR, mapping,
planner, tracking, rapier at 50 Hz) with ``--world`` so that every count is generated on the
lattice; its table's ``RTF`` column (simulated s / CPU s of the bench thread) is parsed.
ir-sim runs in this process, headless (no figure is ever built), stepping
``env.step()`` under ``time.process_time()``; each run stops at ``--seconds`` of simulated
time, when every robot has arrived, or after ``--max-cpu`` CPU seconds, whichever comes first.
Nothing is extrapolated: the simulated seconds reached are reported with the RTF over them.

    python3 benches/irsim_compare.py --counts 1,10,100 --seconds 20 --json irsim_vs_orion.json

Needs ``pip install -r benches/irsim_requirements.txt`` (ir-sim and its numpy / shapely /
matplotlib / PyYAML) and Python >= 3.11 (``tomllib``).
"""
from __future__ import annotations

import os

# One thread everywhere (orion-sim's bench is single-threaded) and no display: set before
# numpy / matplotlib are imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ["MPLBACKEND"] = "Agg"

import argparse
import heapq
import json
import math
import random
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
LATTICE = 4.0  # m, the node spacing `orion-sim bench loop` places robots on
WALL_THICKNESS = 0.2  # m, src/world/world.rs
PLACEMENT_MARGIN = 0.6  # m, added to the footprint's bounding radius (src/cli/bench_loop.rs)


# --------------------------------------------------------------------------------------------
# World


@dataclass(frozen=True)
class Rect:
    """An oriented rectangle: centre, yaw (rad), extents along its own x and y (m)."""

    cx: float
    cy: float
    yaw: float
    sx: float
    sy: float

    @staticmethod
    def from_min_max(x0: float, y0: float, x1: float, y1: float) -> "Rect":
        return Rect((x0 + x1) / 2, (y0 + y1) / 2, 0.0, x1 - x0, y1 - y0)

    def distance_to_point(self, x: float, y: float) -> float:
        s, c = math.sin(self.yaw), math.cos(self.yaw)
        dx, dy = x - self.cx, y - self.cy
        lx = abs(c * dx + s * dy) - self.sx / 2
        ly = abs(-s * dx + c * dy) - self.sy / 2
        return math.hypot(max(lx, 0.0), max(ly, 0.0))

    def corners(self) -> list[tuple[float, float]]:
        s, c = math.sin(self.yaw), math.cos(self.yaw)
        hx, hy = self.sx / 2, self.sy / 2
        return [
            (self.cx + c * px - s * py, self.cy + s * px + c * py)
            for px, py in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
        ]


@dataclass
class World:
    name: str
    bounds: tuple[float, float, float, float]  # min_x, min_y, max_x, max_y
    walls: bool
    shelves: list[Rect]
    obstacles: list[Rect]

    def truth(self) -> list[Rect]:
        """Shelves then free-standing obstacles (what `World::truth` iterates)."""
        return self.shelves + self.obstacles

    def wall_rects(self) -> list[Rect]:
        """The four walls just outside the bounds, as `World::wall_rects` builds them."""
        if not self.walls:
            return []
        x0, y0, x1, y1 = self.bounds
        t = WALL_THICKNESS
        return [
            Rect.from_min_max(x0 - t, y0 - t, x1 + t, y0),
            Rect.from_min_max(x0 - t, y1, x1 + t, y1 + t),
            Rect.from_min_max(x0 - t, y0, x0, y1),
            Rect.from_min_max(x1, y0, x1 + t, y1),
        ]

    def colliders(self) -> list[Rect]:
        """Every fixed collider of the physics scene: truth plus walls."""
        return self.truth() + self.wall_rects()

    def is_clear(self, x: float, y: float, radius: float) -> bool:
        """`World::is_clear`: inside the bounds by `radius` and farther than it from the truth."""
        x0, y0, x1, y1 = self.bounds
        if x - radius < x0 or x + radius > x1 or y - radius < y0 or y + radius > y1:
            return False
        return all(r.distance_to_point(x, y) > radius for r in self.truth())


def load_world(path: Path) -> World:
    """Reads a `[bounds]` world TOML and expands its shelves, rows and obstacles."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    if "bounds" not in doc:
        raise SystemExit(f"{path}: only [bounds] worlds are supported (no [grid] / [gazebo])")

    def rect(entry: dict) -> Rect:
        (cx, cy), (sx, sy) = entry["center"], entry["size"]
        return Rect(float(cx), float(cy), float(entry.get("yaw", 0.0)), float(sx), float(sy))

    shelves = [rect(s) for s in doc.get("shelves", [])]
    for row in doc.get("shelf_rows", []):
        (ox, oy), (dx, dy), (sx, sy) = row["origin"], row["step"], row["size"]
        yaw = float(row.get("yaw", 0.0))
        shelves += [Rect(ox + k * dx, oy + k * dy, yaw, sx, sy) for k in range(int(row["count"]))]
    b = doc["bounds"]
    return World(
        name=doc.get("name", path.stem),
        bounds=(b["min"][0], b["min"][1], b["max"][0], b["max"][1]),
        walls=bool(doc.get("walls", True)),
        shelves=shelves,
        obstacles=[rect(o) for o in doc.get("obstacles", [])],
    )


# --------------------------------------------------------------------------------------------
# Robot


@dataclass
class Robot:
    """What both simulators need from the URDF, in SI units."""

    name: str
    length: float  # footprint along base_link x (m)
    width: float  # footprint along base_link y (m)
    wheel_separation: float
    max_speed: float  # m/s: wheel rim speed limit
    max_wheel_accel: float  # m/s^2 at the rim
    lidar_mount: tuple[float, float, float]  # x, y, yaw in base_link
    beams: int
    angle_min: float
    angle_max: float
    range_min: float
    range_max: float
    lidar_hz: float
    noise_std: float

    @property
    def max_yaw_rate(self) -> float:
        return 2.0 * self.max_speed / self.wheel_separation

    @property
    def max_yaw_accel(self) -> float:
        return 2.0 * self.max_wheel_accel / self.wheel_separation

    @property
    def bounding_radius(self) -> float:
        return 0.5 * math.hypot(self.length, self.width)


def _floats(text: str | None, n: int = 3) -> list[float]:
    vals = [float(v) for v in (text or "").split()]
    return (vals + [0.0] * n)[:n]


def load_robot(path: Path, range_max: float | None) -> Robot:
    """Reads the base_link collision box, the diff-drive plugin, the wheels and the ray sensor."""
    root = ET.parse(path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}

    box = links["base_link"].find("collision/geometry/box")
    if box is None:
        raise SystemExit(f"{path}: base_link has no <collision><box> (only box footprints supported)")
    length, width, _ = _floats(box.get("size"))

    plugin = next(
        (p for p in root.iter("plugin") if "diff_drive" in (p.get("filename") or "")), None
    )
    if plugin is None:
        raise SystemExit(f"{path}: no gazebo_ros diff-drive plugin")
    separation = float(plugin.findtext("wheel_separation"))
    wheel_radius = float(plugin.findtext("wheel_diameter")) / 2
    accel = float(plugin.findtext("max_wheel_acceleration") or 1.0)
    limits = []
    for tag in ("left_joint", "right_joint"):
        limit = joints[plugin.findtext(tag)].find("limit")
        if limit is not None and limit.get("velocity"):
            limits.append(float(limit.get("velocity")))
    max_speed = min(limits) * wheel_radius if limits else 1.0

    sensor = next((s for s in root.iter("sensor") if s.get("type") in ("ray", "gpu_ray")), None)
    if sensor is None:
        raise SystemExit(f"{path}: no <sensor type=\"ray\">")
    link = next(
        g.get("reference") for g in root.findall("gazebo") if g.find("sensor") is sensor
    )
    mount = next(j for j in joints.values() if j.find("child").get("link") == link)
    mx, my, _ = _floats(mount.find("origin").get("xyz"))
    _, _, myaw = _floats(mount.find("origin").get("rpy"))
    horizontal = sensor.find("ray/scan/horizontal")
    rng = sensor.find("ray/range")
    return Robot(
        name=root.get("name", path.stem),
        length=length,
        width=width,
        wheel_separation=separation,
        max_speed=max_speed,
        max_wheel_accel=accel,
        lidar_mount=(mx, my, myaw),
        beams=int(horizontal.findtext("samples")),
        angle_min=float(horizontal.findtext("min_angle")),
        angle_max=float(horizontal.findtext("max_angle")),
        range_min=float(rng.findtext("min")),
        range_max=range_max if range_max is not None else float(rng.findtext("max")),
        lidar_hz=float(sensor.findtext("update_rate") or 10.0),
        noise_std=float(sensor.findtext("ray/noise/stddev") or 0.0),
    )


# --------------------------------------------------------------------------------------------
# Placements and lattice routes


def lattice_points(world: World, radius: float) -> list[tuple[float, float]]:
    """The free 4 m lattice points, in the order `bench loop` scans them (x outer, y inner)."""
    x0, y0, x1, y1 = world.bounds
    points = []
    x = math.ceil(x0 / LATTICE) * LATTICE
    while x <= x1:
        y = math.ceil(y0 / LATTICE) * LATTICE
        while y <= y1:
            if world.is_clear(x, y, radius + PLACEMENT_MARGIN):
                points.append((x, y))
            y += LATTICE
        x += LATTICE
    return points


def place_robots(points, n: int, seed: int) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Distinct starts, each with a target that is another free point (bench loop's rule)."""
    rng = random.Random(seed)
    starts, targets = points[:], points[:]
    rng.shuffle(starts)
    rng.shuffle(targets)
    if n > len(starts):
        print(f"note: only {len(starts)} free lattice points; using {len(starts)} robots", file=sys.stderr)
        n = len(starts)
    out = []
    for i in range(n):
        s = starts[i]
        ring = (targets[k % len(targets)] for k in range(i, i + len(targets)))
        t = next((p for p in ring if p != s), targets[i])
        out.append((s, t))
    return out


class LatticeRouter:
    """Shortest paths over the free lattice points, 8-connected where the segment is clear."""

    def __init__(self, world: World, points, clearance: float):
        import shapely
        from shapely.geometry import LineString, Polygon

        obstacles = shapely.union_all([Polygon(r.corners()) for r in world.colliders()])
        shapely.prepare(obstacles)
        index = set(points)
        self.edges: dict[tuple[float, float], list[tuple[tuple[float, float], float]]] = {p: [] for p in points}
        for p in points:
            for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
                q = (p[0] + dx * LATTICE, p[1] + dy * LATTICE)
                if q in index and obstacles.distance(LineString([p, q])) > clearance:
                    d = math.hypot(q[0] - p[0], q[1] - p[1])
                    self.edges[p].append((q, d))
                    self.edges[q].append((p, d))

    def route(self, start, goal) -> list[tuple[float, float]] | None:
        """Dijkstra; the waypoints after `start`, ending at `goal` (None when unreachable)."""
        dist, prev, heap = {start: 0.0}, {}, [(0.0, start)]
        while heap:
            d, p = heapq.heappop(heap)
            if p == goal:
                path = [p]
                while path[-1] != start:
                    path.append(prev[path[-1]])
                return path[::-1][1:]
            if d > dist[p]:
                continue
            for q, w in self.edges[p]:
                if d + w < dist.get(q, math.inf):
                    dist[q], prev[q] = d + w, p
                    heapq.heappush(heap, (d + w, q))
        return None


# --------------------------------------------------------------------------------------------
# ir-sim


def irsim_config(world: World, robot: Robot, plans, step_time: float, collision: str, goal_tol: float) -> dict:
    """The ir-sim YAML document: world, one robot group, one static obstacle group."""
    x0, y0, x1, y1 = world.bounds
    rects = world.colliders()
    t = WALL_THICKNESS if world.walls else 0.0
    mx, my, myaw = robot.lidar_mount
    return {
        "world": {
            "width": (x1 - x0) + 2 * t,
            "height": (y1 - y0) + 2 * t,
            "offset": [x0 - t, y0 - t],
            "step_time": step_time,
            "sample_time": step_time,
            "collision_mode": collision,
        },
        "robot": [
            {
                "number": len(plans),
                "distribution": {"name": "manual"},
                "kinematics": {"name": "diff"},
                "shape": {"name": "rectangle", "length": robot.length, "width": robot.width},
                "state": [[s[0], s[1], 0.0] for s, _ in plans],
                "goal": [[[w[0], w[1], 0.0] for w in way] for _, way in plans],
                "goal_threshold": goal_tol,
                "vel_max": [robot.max_speed, robot.max_yaw_rate],
                "vel_min": [-robot.max_speed, -robot.max_yaw_rate],
                "acce": [robot.max_wheel_accel, robot.max_yaw_accel],
                "behavior": {"name": "dash", "angle_tolerance": 0.1},
                "sensors": [
                    {
                        "name": "lidar2d",
                        "range_min": robot.range_min,
                        "range_max": robot.range_max,
                        "angle_range": robot.angle_max - robot.angle_min,
                        "number": robot.beams,
                        "scan_time": step_time,
                        "offset": [mx, my, myaw],
                        "noise": robot.noise_std > 0,
                        "std": robot.noise_std,
                    }
                ],
            }
        ],
        "obstacle": [
            {
                "number": len(rects),
                "distribution": {"name": "manual"},
                "shape": [{"name": "rectangle", "length": r.sx, "width": r.sy} for r in rects],
                "state": [[r.cx, r.cy, r.yaw] for r in rects],
            }
        ],
    }


def robot_returns(env) -> int:
    """Beams of the last scans whose return lies on another robot's footprint (diagnostic)."""
    import numpy as np
    import shapely

    robots = env.robot_list
    hits = 0
    for r in robots:
        scan = r.get_lidar_scan()
        o = r.lidar.lidar_origin[:, 0]
        ang = o[2] + r.lidar.angle_list
        valid = np.asarray(scan["valid"], dtype=bool)
        rng = np.asarray(scan["ranges"])[valid]
        px, py = o[0] + rng * np.cos(ang[valid]), o[1] + rng * np.sin(ang[valid])
        others = [q.geometry for q in robots if q is not r]
        if not others or px.size == 0:
            continue
        pts = shapely.points(px, py)
        near = np.zeros(px.size, dtype=bool)
        for g in others:
            near |= shapely.distance(pts, g) < 0.05
        hits += int(near.sum())
    return hits


def import_irsim():
    """Imports ir-sim with matplotlib on Agg. Its import walks a list of interactive backends
    (TkAgg, Qt5Agg) and prints each failure; that chatter is swallowed here."""
    import contextlib
    import io

    try:
        import matplotlib

        with contextlib.redirect_stdout(io.StringIO()):
            import irsim
    except ImportError as e:
        raise SystemExit(f"ir-sim is not importable ({e}): pip install -r benches/irsim_requirements.txt")
    matplotlib.use("Agg")
    return irsim


def run_irsim(world: World, robot: Robot, n: int, args) -> dict:
    """Builds the scene for `n` robots and steps it; returns what was measured."""
    import yaml

    irsim = import_irsim()
    radius = robot.bounding_radius
    points = lattice_points(world, radius)
    router = LatticeRouter(world, points, radius + 0.1)
    plans, straight = [], 0
    for s, t in place_robots(points, n, args.seed):
        way = router.route(s, t)
        if way is None:
            way, straight = [t], straight + 1
        plans.append((s, way))

    with tempfile.TemporaryDirectory() as tmp:
        cfg_path = Path(tmp) / "warehouse_irsim.yaml"
        cfg = irsim_config(world, robot, plans, args.step_time, args.irsim_collision, args.goal_tolerance)
        cfg_path.write_text(yaml.safe_dump(cfg))
        build0 = time.process_time()
        env = irsim.make(str(cfg_path), headless=True, log_level="ERROR", seed=args.seed)
        build_cpu = time.process_time() - build0

    max_steps = int(round(args.seconds / args.step_time))
    steps, capped = 0, False
    cpu0, wall0 = time.process_time(), time.perf_counter()
    while steps < max_steps:
        env.step()
        steps += 1
        if env.done():
            break
        if time.process_time() - cpu0 >= args.max_cpu:
            capped = steps < max_steps
            break
    cpu = time.process_time() - cpu0
    wall = time.perf_counter() - wall0
    sim = steps * args.step_time
    arrived = sum(bool(r.arrive) for r in env.robot_list)
    collided = sum(bool(r.collision) for r in env.robot_list)
    seen = robot_returns(env)
    result = {
        "robots": len(env.robot_list),
        "obstacles": len(env.obstacle_list),
        "steps": steps,
        "sim_s": round(sim, 3),
        "cpu_s": round(cpu, 4),
        "wall_s": round(wall, 4),
        "rtf": sim / cpu if cpu > 0 else None,
        "capped_by_max_cpu": capped,
        "arrived": arrived,
        "in_collision": collided,
        "robot_beams_last_scan": seen,
        "straight_line_goals": straight,
        "build_cpu_s": round(build_cpu, 3),
    }
    del env
    return result


# --------------------------------------------------------------------------------------------
# orion-sim


def orion_command(arg: str | None) -> list[str]:
    if arg:
        return [arg]
    default = REPO / "target" / "release" / "orion-sim"
    if default.exists():
        return [str(default)]
    if shutil.which("cargo"):
        return ["cargo", "run", "--release", "--quiet", "--"]
    raise SystemExit("no orion-sim binary: build it (cargo build --release) or pass --orion-sim PATH")


def run_orion(args, counts: list[int]) -> tuple[dict[int, dict], str, list[str]]:
    """`orion-sim bench loop` (or `bench physics`) for all counts; its table rows by robot count.

    The CPU real-time factor is the `RTF` column of `bench loop` and the `RTF_cpu` column of
    `bench physics` (whose `RTF` is the wall one); it is returned as `rtf`.
    """
    common = ["--robots", ",".join(map(str, counts)), "--seconds", str(args.seconds), "--seed", str(args.seed)]
    if args.orion_bench == "loop":
        sub = ["bench", "loop", "--scenario", str(args.scenario), "--world", str(args.world)]
        rtf_col, sim_col = "RTF", "sim_s"
    else:
        sub = ["bench", "physics", "--world", str(args.world), "--urdf", str(args.urdf)]
        rtf_col, sim_col = "RTF_cpu", None
    cmd = orion_command(args.orion_sim) + sub + common
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"orion-sim failed ({proc.returncode}): {' '.join(cmd)}")
    lines = proc.stdout.splitlines()
    header, rows = None, {}
    text_cols = {"lidar", "arrived", "static/robot"}
    for line in lines:
        cols = line.split()
        if cols[:1] == ["robots"] and "lidar" in cols:
            header = cols
        elif header and len(cols) == len(header) and cols[0].isdigit():
            row = {k: (v if k in text_cols else float(v) if v != "-" else math.nan) for k, v in zip(header, cols)}
            if row["lidar"] != "binned":
                continue
            # A run too short for the thread clock reads 0 CPU s and an infinite RTF: no number.
            row = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
            row["rtf"] = row[rtf_col]
            # bench physics has no sim_s column: it always runs `steps` physics steps
            row["sim_s"] = row[sim_col] if sim_col else args.seconds
            rows[int(row["robots"])] = row
    if header is None:
        sys.stderr.write(proc.stdout)
        raise SystemExit("could not find the benchmark table in orion-sim's output")
    return rows, lines[0] if lines else "", cmd


# --------------------------------------------------------------------------------------------


def fmt(x, spec=".1f") -> str:
    return "-" if x is None else format(x, spec)


def report(world, robot, counts, irsim_rows, orion_rows, orion_banner, orion_cmd, args) -> list[dict]:
    """Prints the table and one line per simulator; returns the table rows for the JSON."""
    print(f"\nwarehouse {world.name}: {len(world.shelves)} shelves + {len(world.obstacles)} obstacles"
          f" + {len(world.wall_rects())} walls; robot {robot.name}: {robot.length} x {robot.width} m box,"
          f" {robot.max_speed:.2f} m/s, {robot.beams} beams, {robot.range_max:g} m,"
          f" {math.degrees(robot.angle_max - robot.angle_min):.0f} deg")
    print(f"{'robots':>6} | {'ir-sim sim_s':>12} {'ir-sim RTF':>10} | {'orion sim_s':>11} {'orion-sim RTF':>13}"
          f" | {'ratio (orion/irsim)':>19}")
    table = []
    for n in counts:
        i, o = irsim_rows.get(n), orion_rows.get(n)
        i_rtf = i["rtf"] if i else None
        o_rtf = o["rtf"] if o else None
        ratio = o_rtf / i_rtf if i_rtf and o_rtf else None
        mark = "*" if i and i["capped_by_max_cpu"] else " "
        print(f"{n:>6} | {fmt(i and i['sim_s']):>11}{mark} {fmt(i_rtf, '.2f'):>10} | {fmt(o and o['sim_s']):>11}"
              f" {fmt(o_rtf):>13} | {fmt(ratio, '.0f') + 'x' if ratio else '-':>19}")
        table.append({"robots": n, "irsim": i, "orion": o, "ratio_orion_over_irsim": ratio})
    if any(i["capped_by_max_cpu"] for i in irsim_rows.values()):
        print(f"  * ir-sim stopped by --max-cpu {args.max_cpu:g} s before {args.seconds:g} s sim;"
              " RTF over the sim time reached")

    if irsim_rows:
        irsim = import_irsim()
        steps = ", ".join(f"{n}: {r['steps']}" for n, r in irsim_rows.items())
        seen = ", ".join(f"{n}: {r['robot_beams_last_scan']}" for n, r in irsim_rows.items())
        print(f"ir-sim {irsim.__version__}: env.step() every {args.step_time:g} s sim (steps by count: {steps}),"
              f" kinematic diff drive, collision_mode {args.irsim_collision}; each step one {robot.beams}-beam"
              f" lidar2d sweep per robot ({robot.beams / args.step_time:.0f} beams/s/robot); dash through lattice"
              f" waypoints; headless, RTF = sim s / time.process_time(). Robots see each other: yes (every robot"
              f" is in the lidar's scan set); beams ending on another robot in the last sweep, by count: {seen}")
    if orion_rows:
        shown = " ".join(
            [Path(orion_cmd[0]).name]
            + [Path(c).relative_to(REPO).as_posix() if c.startswith(str(REPO)) else c for c in orion_cmd[1:]]
        )
        steps = ", ".join(f"{n}: {round(r['sim_s'] * 50)}" for n, r in orion_rows.items())
        work = ("LiDAR with noise, dropout and motion distortion, mapping, belief refresh, greedy planner, tracking"
                if args.orion_bench == "loop"
                else "LiDAR with the URDF noise, dropout and motion distortion, waypoint trackers")
        print(f"orion-sim: `{shown}`: rapier2d at 50 Hz (physics steps by count: {steps}), one {robot.beams}-beam"
              f" sweep per robot at 10 Hz ({robot.beams * 10} beams/s/robot), {work}; RTF = sim s / CPU s of the"
              f" bench thread. Robots see each other: yes (every sweep casts against the other robots' colliders)")
        print(f"  {orion_banner}")
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", default="1,10,100", help="robot counts, comma-separated (default 1,10,100)")
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run (default 20)")
    ap.add_argument("--max-cpu", type=float, default=120.0, help="CPU-second cap per ir-sim run (default 120)")
    ap.add_argument("--world", type=Path, default=Path("worlds/warehouse_70x60.toml"),
                    help="[bounds] world TOML, relative to the repo root (default worlds/warehouse_70x60.toml)")
    ap.add_argument("--scenario", type=Path, default=Path("scenarios/warehouse_10robots.toml"),
                    help="orion-sim scenario for rates, noise and planner (its world is replaced by --world)")
    ap.add_argument("--urdf", type=Path, default=Path("robots/amr.urdf"),
                    help="robot description (box footprint, diff-drive plugin, ray sensor)")
    ap.add_argument("--range-max", type=float, default=20.0, help="LiDAR range (m), as the scenario's [lidar]")
    ap.add_argument("--seed", type=int, default=1, help="placement seed (both simulators)")
    ap.add_argument("--step-time", type=float, default=0.1, help="ir-sim step (s); one LiDAR sweep per step")
    ap.add_argument("--goal-tolerance", type=float, default=0.5, help="ir-sim waypoint/goal threshold (m)")
    ap.add_argument("--irsim-collision", default="contact", choices=["contact", "stop", "unobstructed"],
                    help="ir-sim collision_mode (default contact: overlaps resolved as rigid contacts)")
    ap.add_argument("--orion-sim", default=None,
                    help="orion-sim binary (default target/release/orion-sim, else cargo run --release --)")
    ap.add_argument("--orion-bench", default="loop", choices=["loop", "physics"],
                    help="orion-sim benchmark: loop (full physics-mode loop, default) or physics"
                         " (rapier + LiDAR + waypoint trackers only, closer to what ir-sim does)")
    ap.add_argument("--skip-orion", action="store_true", help="measure ir-sim only")
    ap.add_argument("--skip-irsim", action="store_true", help="measure orion-sim only")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",") if c.strip()]
    for name in ("world", "scenario", "urdf"):
        p = getattr(args, name)
        setattr(args, name, p if p.is_absolute() else REPO / p)

    world = load_world(args.world)
    robot = load_robot(args.urdf, args.range_max)

    orion_rows, orion_banner, orion_cmd = ({}, "", [])
    if not args.skip_orion:
        orion_rows, orion_banner, orion_cmd = run_orion(args, counts)

    irsim_rows: dict[int, dict] = {}
    if not args.skip_irsim:
        for n in counts:
            r = run_irsim(world, robot, n, args)
            irsim_rows[n] = r
            print(f"  ir-sim {n:>4} robots: {r['steps']} steps, {r['sim_s']:.1f} s sim in {r['cpu_s']:.2f} s CPU"
                  f"{' (capped by --max-cpu)' if r['capped_by_max_cpu'] else ''}", file=sys.stderr)

    table = report(world, robot, counts, irsim_rows, orion_rows, orion_banner, orion_cmd, args)
    if args.json:
        doc = {
            "date": time.strftime("%Y-%m-%d"),
            "world": str(args.world.relative_to(REPO)) if args.world.is_relative_to(REPO) else str(args.world),
            "urdf": str(args.urdf.relative_to(REPO)) if args.urdf.is_relative_to(REPO) else str(args.urdf),
            "seconds": args.seconds,
            "max_cpu": args.max_cpu,
            "seed": args.seed,
            "irsim_step_time": args.step_time,
            "irsim_collision_mode": args.irsim_collision,
            "orion_bench": args.orion_bench,
            "orion_command": orion_cmd,
            "results": table,
        }
        args.json.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
