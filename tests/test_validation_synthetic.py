"""Calibration and alignment recover a known scale, rotation and time offset from a synthetic
video track made from an engine simulation (the double pendulum), in pixels with y down."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from inversim.analysis.compare import compare
from inversim.analysis.tracks import Calibration, read_tracks
from inversim.engine import simulate
from inversim.models.double_pendulum import DoublePendulum, build

SCALE = 2.5e-4  # m per px
ROLL = math.radians(7.0)  # camera rotated against the vertical
PIVOT_PX = np.array([812.0, 233.0])
OFFSET = 0.0825  # s: the camera started this much after the simulation's t = 0
FPS = 400.0


def to_pixels(world):
    """World (m, y up, pivot at the origin) -> image (px, y down, rotated camera)."""
    c, s = math.cos(ROLL), math.sin(ROLL)
    x = (c * world[:, 0] - s * world[:, 1]) / SCALE
    y = (s * world[:, 0] + c * world[:, 1]) / SCALE
    return np.column_stack([PIVOT_PX[0] + x, PIVOT_PX[1] - y])


@pytest.fixture(scope="module")
def simulated():
    params = DoublePendulum(l1=0.16, l2=0.12, m2=0.4, c1=1e-3)
    t = np.arange(0.0, 3.0, 1 / 1000)
    r = simulate(build(params, theta=(-math.pi / 2 + 1.2, -math.pi / 2 + 0.4)), t[-1], t_eval=t,
                 rtol=1e-10, atol=1e-12)
    assert r.status == "success"
    frame = pd.DataFrame({"t": r.t})
    for name, (body, marker) in {"pivot": ("arm1", "pivot"), "elbow": ("arm1", "elbow"),
                                 "tip": ("arm2", "tip")}.items():
        xy = r.point(body, marker)
        frame[f"{name}_x"], frame[f"{name}_y"] = xy[:, 0], xy[:, 1]
    return params, frame


def test_calibration_and_alignment_recover_scale_rotation_offset(simulated, tmp_path):
    params, sim = simulated
    rng = np.random.default_rng(3)
    t_cam = np.arange(0.0, 2.5, 1 / FPS)
    cols = []
    for name in ("pivot", "elbow", "tip"):
        world = np.column_stack([np.interp(t_cam + OFFSET, sim["t"], sim[f"{name}_x"]),
                                 np.interp(t_cam + OFFSET, sim["t"], sim[f"{name}_y"])])
        cols.append(to_pixels(world) + rng.normal(0.0, 0.4, world.shape))
    path = tmp_path / "track.csv"
    np.savetxt(path, np.hstack(cols), delimiter=",", fmt="%.3f")
    tracks = read_tracks(path, frame_rate=FPS, names=["pivot", "elbow", "tip"])
    # image y down, the pivot as origin, the arm length as the known length; gravity known
    # from the camera's plumb line: image direction of world -Y
    down = np.array([math.sin(ROLL), math.cos(ROLL)])  # px, y down
    cal = Calibration.from_known_length(tracks, "pivot", "elbow", params.l1,
                                        origin_marker="pivot", gravity=tuple(down))
    assert cal.scale == pytest.approx(SCALE, rel=2e-3)
    # world = s R(rotation) F p + T with F flipping y: this camera needs rotation = -ROLL
    assert abs(math.remainder(cal.rotation + ROLL, 2 * math.pi)) < 2e-3
    world = cal.apply(tracks)
    result = compare(sim, world, {"elbow": "elbow", "tip": "tip"}, offset="search",
                     search=(-0.3, 0.3))
    assert result.offset == pytest.approx(OFFSET, abs=1e-3)
    rmse = result.summary.set_index("name").loc["tip", "rmse"]
    assert rmse < 5 * 0.4 * SCALE  # a few pixels' noise, no systematic error left
