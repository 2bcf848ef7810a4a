"""The rigid world: the wrist joint the liquid and the camera follow."""

import numpy as np
import pytest

from pour_gym.world.catalog import get_bottle, get_cup
from pour_gym.world.scene import Scene


def _commands(seed, n):
    rng = np.random.default_rng(seed)
    # Control steps of 24 substeps: random speeds (past both joint limits), sudden reversals.
    return np.clip(rng.normal(0.4, 0.9, n), -1.0, 1.0)


@pytest.mark.parametrize("payload_kg", [0.0, 0.6])
def test_wrist_integration_is_pybullets_velocity_motor(payload_kg):
    """``Scene.step`` integrates the ramped, limited command itself; PyBullet's motor (stepped
    24 times a control step) gives the same joint trajectory."""
    a = Scene(get_bottle("small_opening"), get_cup("blue"))
    b = Scene(get_bottle("small_opening"), get_cup("blue"))
    a.reset(0.0)
    b.reset(0.0)
    a.set_payload(payload_kg)
    b.set_payload(payload_kg)
    reached_limit = False
    for cmd in _commands(0, 150):
        poses = a.step(float(cmd), 24)
        b._step_motor(float(cmd), 24)
        assert len(poses) == 24
        assert abs(a.wrist_angle() - b.wrist_angle()) < 1e-12
        assert abs(a.wrist_velocity() - b.wrist_velocity()) < 1e-12
        np.testing.assert_allclose(poses[-1].position, b.bottle_pose().position, atol=1e-12)
        reached_limit |= a.wrist_angle() >= a.wrist.upper_limit - 1e-9
        assert a.wrist.lower_limit - 1e-9 <= a.wrist_angle() <= a.wrist.upper_limit + 0.01
    assert reached_limit
    a.close()
    b.close()


def test_scenes_sharing_the_client_each_render_their_own_bodies():
    """Every scene of a process shares one PyBullet client, which holds the bodies of the scene
    that used it last: each renders its own cup, bottle and wrist angle, the same to the bit
    whichever scene rendered between."""
    a = Scene(get_bottle("small_opening"), get_cup("blue"))
    b = Scene(get_bottle("wide_opening"), get_cup("text"))
    view = Scene.view_matrix((-0.25, 0.0, 0.75), (0.0, 0.0, 0.05), (1.0, 0.0, 0.0))
    proj = Scene.projection_matrix(-0.08, 0.08, -0.06, 0.06, 0.3, 2.0)
    a.reset(0.0)
    b.reset(0.0)
    first = [x.copy() for x in a.render(80, 60, view, proj)]
    other = b.render(80, 60, view, proj)
    again = a.render(80, 60, view, proj)
    for x, y in zip(first, again, strict=True):
        np.testing.assert_array_equal(x, y)
    assert np.mean(first[1] != other[1]) > 0.05  # another cup and bottle
    a.reset(1.2)
    assert np.mean(a.render(80, 60, view, proj)[1] != first[1]) > 0.01  # the joint's state
    assert a._client() == b._client()
    a.close()
    b.close()


def test_substep_poses_follow_the_ramp():
    s = Scene(get_bottle("small_opening"), get_cup("blue"))
    s.reset(0.0)
    poses = s.step(1.0, 24)
    angles = [np.arctan2(p.rotation[2, 1], p.rotation[1, 1]) for p in poses]
    # The speed ramps by max_accel * substep per substep from rest: angles grow quadratically.
    dv = s.wrist.max_accel * s.substep
    expect = np.cumsum(dv * np.arange(1, 25)) * s.substep
    np.testing.assert_allclose(angles, expect, atol=1e-12)
    for p, ang in zip(poses, angles, strict=True):
        np.testing.assert_allclose(p.position, s.bottle_pose_at(ang).position, atol=1e-12)
        np.testing.assert_allclose(p.rotation, s.bottle_pose_at(ang).rotation, atol=1e-12)
    s.close()


def test_a_steps_poses_are_the_bottles_pose_at_each_substeps_angle():
    """``Scene.bottle_poses_at`` holds the substeps' poses as arrays (``Poses``): item by item,
    sliced and as the arrays the liquids read, they are ``bottle_pose_at`` of each angle."""
    from pour_gym.world.transforms import pose_arrays

    s = Scene(get_bottle("small_opening"), get_cup("blue"))
    angles = np.linspace(0.0, 2.0, 24)
    poses = s.bottle_poses_at(angles)
    one = [s.bottle_pose_at(float(a)) for a in angles]
    assert len(poses) == 24 and len(list(poses)) == 24
    for p, q in zip(poses, one, strict=True):
        np.testing.assert_allclose(p.position, q.position, atol=1e-15)
        np.testing.assert_allclose(p.rotation, q.rotation, atol=1e-15)
    np.testing.assert_array_equal(poses[-1].position, poses[23].position)
    tail = poses[20:]
    assert len(tail) == 4
    np.testing.assert_array_equal(tail[0].rotation, poses[20].rotation)
    for rs, ts in (pose_arrays(poses), pose_arrays(one)):
        np.testing.assert_allclose(rs, np.array([q.rotation for q in one]), atol=1e-15)
        np.testing.assert_allclose(ts, np.array([q.position for q in one]), atol=1e-15)
    s.close()
