"""Fixtures for the recorder's reader tests.

The recordings come from `ORION_RECORD_DEMO_DIR` when set (the Rust test
`tests/record_python.rs` writes them there and then runs this suite); otherwise the
`orion-sim` binary (`ORION_SIM_BIN`, or built here with cargo) writes them with its hidden
`testkit` subcommands. Either way the directory holds demo.mcap, demo_bag/ (a rosbag2 bag
directory), demo.json (the generator's parameters), killed.mcap (a recording whose process
was killed with SIGKILL), and physics.mcap + physics.json (a recorded physics run and the
simulated values).

The expected values are recomputed from the closed forms documented in
src/record/synthetic.rs, not read back from the recorder.
"""

import json
import math
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def _orion_sim() -> str:
    if exe := os.environ.get("ORION_SIM_BIN"):
        return exe
    out = subprocess.run(
        ["cargo", "build", "--quiet", "--bin", "orion-sim", "--message-format=json"],
        cwd=REPO,
        check=True,
        stdout=subprocess.PIPE,
        text=True,
    ).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "orion-sim":
            if msg.get("executable"):
                return msg["executable"]
    raise RuntimeError("cargo did not report the orion-sim executable")


def kill_while_recording(cmd: list, path: Path, min_bytes: int = 80_000) -> None:
    """Starts a recording process, waits until its file holds `min_bytes`, SIGKILLs it."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    try:
        while not (path.exists() and path.stat().st_size >= min_bytes):
            if proc.poll() is not None:
                raise RuntimeError(f"recording process exited early ({proc.returncode})")
            if time.monotonic() > deadline:
                raise RuntimeError("recording process wrote too little in 60 s")
            time.sleep(0.005)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()


@pytest.fixture(scope="session")
def demo_dir(tmp_path_factory) -> Path:
    if d := os.environ.get("ORION_RECORD_DEMO_DIR"):
        return Path(d)
    exe = _orion_sim()
    d = tmp_path_factory.mktemp("record_demo")
    subprocess.run([exe, "testkit", "demo-set", str(d)], check=True, stdout=subprocess.DEVNULL)
    kill_while_recording([exe, "testkit", "record-forever", str(d / "killed.mcap")], d / "killed.mcap")
    scenario = REPO / "scenarios" / "office_rehearsal.toml"
    subprocess.run(
        [exe, "testkit", "physics-run", str(d), "--scenario", str(scenario), "--seconds", "20"],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return d


@pytest.fixture(scope="session")
def params(demo_dir) -> dict:
    return json.loads((demo_dir / "demo.json").read_text())


# The generator's closed forms (src/record/synthetic.rs).


def odom_pose(i: int, k: int):
    return (1.0 + i + 0.01 * k, 2.0 + 0.5 * i, 0.1 * i + 0.001 * k)


def scan_range(i: int, s: int, j: int) -> np.float32:
    if (j + s + i) % 7 == 0:
        return np.float32(math.inf)
    return np.float32(0.5 + 0.01 * j + 0.1 * i + 0.001 * (s % 100))


def map_cell(topic_index: int, c: int, m: int) -> int:
    return [-1, 0, 100][(c + topic_index + m) % 3]


MAP_TOPICS = ["/map/prior", "/map/truth", "/map/current", "/map/combined"]


def yaw_of(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
