"""Wrist force sensor (tare, sign, frame, noise) and the ray-cast preview sensor."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
from _xy_body import RADIUS, TOOL_MASS, xy_world
from numpy.testing import assert_allclose

from bullet_scene.sensors import (
    WORKPIECE_RAY_GROUP,
    PreviewSensor,
    WristForceSensor,
    exact_preview,
)
from bullet_scene.workpieces import BUILTIN_CONTOURS, make_workpiece

PLACE = ((0.46, 0.10), -math.pi / 2)


def placed(name: str):
    return make_workpiece(name).transformed(*PLACE)


def _hold(body, xy, steps: int, force=None) -> None:
    for _ in range(steps):
        body.servo(*xy)
        if force is not None:
            pb.applyExternalForce(body.body, body.roller_link, force, body.centre(),
                                  pb.WORLD_FRAME, physicsClientId=body.client)
        pb.stepSimulation(physicsClientId=body.client)


def test_force_sensor_tare_sign_and_frame(tmp_path: Path) -> None:
    with xy_world(tmp_path) as (cid, body):
        xy = (0.4, 0.0)
        body.reset(*xy)
        sensor = WristForceSensor(cid, body.body, body.sensor_joint)
        _hold(body, xy, 30)
        # untared: the parent (carriage) carries the tool's weight
        assert_allclose(sensor.reaction_world(), [0, 0, TOOL_MASS * 9.81], atol=1e-9)
        sensor.tare()
        assert_allclose(sensor.force_world(), 0.0, atol=1e-9)
        _hold(body, xy, 200, force=(3.0, -5.0, 0.0))
        # the force exerted on the tool, in world (= tool-frame) axes
        assert_allclose(sensor.force_world(), [3.0, -5.0, 0.0], atol=1e-6)
        assert_allclose(sensor.read(), [3.0, -5.0], atol=1e-6)


def test_force_sensor_noise_is_seeded(tmp_path: Path) -> None:
    def readings(seed: int) -> np.ndarray:
        with xy_world(tmp_path) as (cid, body):
            body.reset(0.4, 0.0)
            rng = np.random.default_rng(seed)
            sensor = WristForceSensor(cid, body.body, body.sensor_joint, noise_std=0.5, rng=rng)
            _hold(body, (0.4, 0.0), 10)
            sensor.tare()
            return np.array([sensor.read() for _ in range(2000)])

    a, b, c = readings(7), readings(7), readings(8)
    assert_allclose(a, b, atol=0)
    assert not np.allclose(a, c)
    assert a.std(axis=0) == pytest.approx([0.5, 0.5], rel=0.06)
    assert_allclose(a.mean(axis=0), 0.0, atol=0.04)


def _preview_world(tmp_path: Path, name: str):
    wp = placed(name)
    ctx = xy_world(tmp_path)
    cid, body = ctx.__enter__()
    wp_body = wp.build_body(cid, body.tcp_z)
    pb.setCollisionFilterGroupMask(wp_body, -1, WORKPIECE_RAY_GROUP, 1, physicsClientId=cid)
    return ctx, cid, body, wp, wp_body


@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
@pytest.mark.parametrize("n_points", [5, 50, 100])
def test_preview_rays_match_exact_geometry(tmp_path: Path, name: str, n_points: int) -> None:
    ctx, cid, body, wp, wp_body = _preview_world(tmp_path, name)
    try:
        sensor = PreviewSensor(cid, wp_body, body.tcp_z)
        spacing = 0.093 * 0.028 if n_points == 50 else 0.02 * 0.028
        for s in np.linspace(0.0, wp.length - 0.02, 25):
            centre = wp.point_at(s) + (RADIUS - 0.8e-3) * wp.normal_at(s)
            body.reset(*centre)  # the roller sits where the first rays cross
            pb.stepSimulation(physicsClientId=cid)
            q = wp.query(centre)
            got = sensor.measure(centre, q.normal, q.tangent, spacing, n_points)
            ref = exact_preview(wp, centre, q.normal, q.tangent, spacing, n_points)
            assert got.offsets.shape == (n_points,)
            assert_allclose(got.edge_now, ref.edge_now, atol=1e-6)
            both = np.isfinite(ref.offsets)
            assert np.array_equal(both, np.isfinite(got.offsets))
            assert_allclose(got.offsets[both], ref.offsets[both], atol=1e-6)
        assert sensor.foreign_hits == 0
    finally:
        ctx.__exit__(None, None, None)


def test_preview_on_straight_edge_is_zero_and_step_is_exact(tmp_path: Path) -> None:
    ctx, cid, body, wp, wp_body = _preview_world(tmp_path, "step")
    try:
        sensor = PreviewSensor(cid, wp_body, body.tcp_z)
        s0 = 0.05
        centre = wp.point_at(s0) + (RADIUS - 1e-3) * wp.normal_at(s0)
        body.reset(*centre)
        n, t = wp.normal_at(s0), wp.tangent_at(s0)
        spacing = 0.01
        got = sensor.measure(centre, n, t, spacing, 20)
        ahead = s0 + spacing * np.arange(1, 21)
        # convex 30° step at s = 0.15: the edge falls away from the tool by tan(30°) per metre
        expect = -np.tan(math.radians(30)) * np.clip(ahead - 0.15, 0, None)
        assert_allclose(got.offsets, expect, atol=1e-6)
        assert_allclose(got.offsets[ahead < 0.15], 0.0, atol=1e-9)
    finally:
        ctx.__exit__(None, None, None)


def test_rays_never_hit_the_robot(tmp_path: Path) -> None:
    """Rays crossing the roller's sphere: with the filter they pass it; without, they stop."""
    ctx, cid, body, wp, wp_body = _preview_world(tmp_path, "straight")
    try:
        s0 = 0.1
        centre = wp.point_at(s0) + (RADIUS - 1e-3) * wp.normal_at(s0)
        body.reset(*centre)
        pb.stepSimulation(physicsClientId=cid)
        n, t = wp.normal_at(s0), wp.tangent_at(s0)
        start = np.append(centre + 0.05 * n, body.tcp_z)
        end = np.append(centre - 0.05 * n, body.tcp_z)
        unfiltered = pb.rayTest(start.tolist(), end.tolist(), physicsClientId=cid)[0]
        assert unfiltered[0] == body.body  # the roller is in the way
        sensor = PreviewSensor(cid, wp_body, body.tcp_z, half_length=0.05)
        got = sensor.measure(centre, n, t, 0.0, 3)
        assert sensor.foreign_hits == 0
        assert_allclose(got.edge_now, -(RADIUS - 1e-3), atol=1e-6)
        assert_allclose(got.offsets, 0.0, atol=1e-9)
    finally:
        ctx.__exit__(None, None, None)


def test_preview_noise_is_seeded(tmp_path: Path) -> None:
    ctx, cid, body, wp, wp_body = _preview_world(tmp_path, "straight")
    try:
        centre = wp.point_at(0.05) + RADIUS * wp.normal_at(0.05)
        n, t = wp.normal_at(0.05), wp.tangent_at(0.05)

        def run(seed: int) -> list:
            s = PreviewSensor(cid, wp_body, body.tcp_z, noise_std=1e-4,
                              rng=np.random.default_rng(seed))
            return [s.measure(centre, n, t, 1e-3, 10) for _ in range(200)]

        a, b = run(1), run(1)
        offsets = np.array([r.offsets for r in a])
        assert_allclose(offsets, np.array([r.offsets for r in b]), atol=0)
        # the noise is on each ray's range reading: the hit points carry it along the normal
        # (the master reads them), the offsets e_i - e_0 carry sqrt(2) times it
        exact = exact_preview(wp, centre, n, t, 1e-3, 10, 0.15)
        along = np.array([(r.hits - exact.hits) @ n for r in a])
        across = np.array([(r.hits - exact.hits) @ t for r in a])
        assert along.std() == pytest.approx(1e-4, rel=0.1)
        assert np.abs(across).max() < 1e-9
        assert offsets.std() == pytest.approx(np.sqrt(2) * 1e-4, rel=0.1)
        assert_allclose([r.edge_now for r in a], exact.edge_now + along[:, 0], atol=1e-12)
    finally:
        ctx.__exit__(None, None, None)


def test_preview_checks_its_arguments() -> None:
    wp = placed("straight")
    with pytest.raises(ValueError, match="unit vectors"):
        exact_preview(wp, (0.4, 0.0), (2.0, 0.0), (0.0, 1.0), 1e-3, 5)
    with pytest.raises(ValueError, match="perpendicular"):
        exact_preview(wp, (0.4, 0.0), (1.0, 0.0), (1.0, 0.0), 1e-3, 5)
