"""The rigid scene in PyBullet: table, cup, and a bottle held by a gripper on a wrist joint.

This is the only module of pour_gym that imports pybullet. It runs in ``p.DIRECT`` mode (no
display). The joint's state lives here (:meth:`Scene.step` integrates it); PyBullet is needed
only to render the rigid scene and to step its motor as the tests' reference, so every scene
of a process shares one physics client (:class:`_Host`), which holds the bodies of the scene
that used it last and builds another's on demand. A client costs ~60 MB once it has rendered
a full frame: one per scene made an env of 30 worlds (one per liquid, bottle and cup) ~1.2 GB.

World frame: table top at z = 0, origin at the centre of the cup's outer bottom, x pointing away
from the camera, z up. The wrist axis is parallel to x, on the cup's +y side; a positive wrist
angle tilts the bottle's mouth toward the cup (-y). The camera of the paper sits 25 cm from the
cup bottom horizontally and 75 cm above it (:attr:`Scene.camera_position`).
"""

from __future__ import annotations

import os
import weakref
from dataclasses import dataclass

import numpy as np
import pybullet as p

from pour_gym.world.geometry import Container
from pour_gym.world.transforms import Pose, Poses, rot_x


@dataclass(frozen=True)
class WristConfig:
    """The wrist joint and where it holds the bottle.

    Attributes:
        pivot: World position of the wrist axis (parallel to x), m. Chosen so that between 60 and
            120 deg of tilt the mouth of a 20 cm bottle stays above the cup's opening, and the
            bottle clears the rim.
        grasp_height: Height on the bottle's axis, above its outer bottom, where the wrist axis
            crosses it, m.
        max_speed: Largest wrist speed, rad/s.
        max_accel: Largest change of the commanded speed, rad/s^2.
        max_torque: Motor torque limit, N m.
        lower_limit: Joint lower limit, rad (0 = upright).
        upper_limit: Joint upper limit, rad (beyond horizontal).
    """

    pivot: tuple[float, float, float] = (0.0, 0.14, 0.17)
    grasp_height: float = 0.090
    max_speed: float = 1.0
    max_accel: float = 5.0
    max_torque: float = 10.0
    lower_limit: float = 0.0
    upper_limit: float = 2.4


#: Camera position of the paper's setup in the world frame, m: 25 cm from the cup bottom
#: horizontally and 75 cm above it. Used by the sensor.
CAMERA_POSITION = (-0.25, 0.0, 0.75)
#: The table: a box whose top is the plane z = 0 (centre of the top, half extents, m; colour).
TABLE_TOP_CENTER = (0.1, 0.1)
TABLE_HALF_EXTENTS = (0.5, 0.5, 0.02)
TABLE_RGBA = (0.55, 0.42, 0.3, 1.0)
#: Direction toward the light of the rendered images (world frame).
LIGHT_DIRECTION = (0.3, -0.5, 1.0)


class _Host:
    """The process's PyBullet client, shared by every :class:`Scene`: it holds one scene's
    bodies at a time, those of the scene that asked for it last (:meth:`client_for`). A forked
    process connects a client of its own (a client is valid in the process that made it)."""

    def __init__(self) -> None:
        self._pid: int | None = None
        self._cid = -1
        self._owner = None  # a weak reference to the scene whose bodies the client holds

    def client_for(self, scene: Scene) -> int:
        """The client, holding ``scene``'s bodies (built afresh when it held another's: the
        same ids, built in the same order) with its joint's state, payload and motor."""
        if self._pid != os.getpid() or not p.isConnected(self._cid):
            self._cid, self._pid, self._owner = p.connect(p.DIRECT), os.getpid(), None
        c = self._cid
        if self._owner is None or self._owner() is not scene:
            p.resetSimulation(physicsClientId=c)
            p.setGravity(0, 0, -9.81, physicsClientId=c)
            p.setTimeStep(scene.substep, physicsClientId=c)
            scene._build(c)
            self._owner = weakref.ref(scene)
        return c

    def release(self, scene: Scene) -> None:
        """Forget ``scene`` (closed): its bodies are rebuilt for whoever asks next."""
        if self._owner is not None and self._owner() is scene:
            self._owner = None


_HOST = _Host()


class Scene:
    """PyBullet world with a static cup and a wrist-held bottle.

    Args:
        bottle: Bottle geometry.
        cup: Cup geometry.
        wrist: Wrist joint parameters.
        substep: PyBullet time step, s (the liquid's substep).
    """

    camera_position = CAMERA_POSITION
    #: The bodies' ids in the client holding them (built in this order after its reset).
    table_id, cup_id, wrist_id = 0, 1, 2

    def __init__(
        self,
        bottle: Container,
        cup: Container,
        wrist: WristConfig | None = None,
        substep: float = 1.0 / 240.0,
    ) -> None:
        self.bottle = bottle
        self.cup = cup
        self.wrist = wrist or WristConfig()
        self.substep = float(substep)
        self.cup_pose = Pose.identity()
        self._closed = False
        self._v_cmd = 0.0  # the ramped speed command, rad/s
        self._angle, self._velocity = 0.0, 0.0  # the joint's state (pushed to PyBullet on use)
        self.payload_kg = 0.0

    def _client(self) -> int:
        """The shared physics client with this scene's bodies, its joint's state, payload and
        resting motor (what ``_step_motor`` drives from).

        Raises:
            RuntimeError: the scene is closed.
        """
        if self._closed:
            raise RuntimeError("this Scene is closed: make a new one")
        c = _HOST.client_for(self)
        w = self.wrist_id
        p.resetJointState(w, 0, self._angle, self._velocity, physicsClientId=c)
        p.changeDynamics(w, 0, mass=self.bottle.empty_mass + self.payload_kg, physicsClientId=c)
        p.setJointMotorControl2(
            w,
            0,
            p.VELOCITY_CONTROL,
            targetVelocity=0.0,
            force=self.wrist.max_torque,
            physicsClientId=c,
        )
        return c

    # A pickled scene carries what it was built from and the joint's state; its bodies are
    # built on use in the unpickling process's client (a number valid in one process alone).

    # ------------------------------------------------------------------ construction
    def _mesh_visual(self, cont: Container, c: int) -> int:
        verts, idx = cont.mesh()
        return p.createVisualShape(
            p.GEOM_MESH,
            vertices=verts.tolist(),
            indices=idx.tolist(),
            rgbaColor=list(cont.color),
            physicsClientId=c,
        )

    def _build(self, c: int) -> None:
        """Build the bodies in client ``c`` (just reset): table, cup, wrist (ids 0, 1, 2)."""
        half = TABLE_HALF_EXTENTS
        table_vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half, rgbaColor=list(TABLE_RGBA), physicsClientId=c
        )
        table_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        table = p.createMultiBody(
            0, table_col, table_vis, basePosition=[*TABLE_TOP_CENTER, -half[2]], physicsClientId=c
        )
        cup = p.createMultiBody(
            0, -1, self._mesh_visual(self.cup, c), basePosition=[0, 0, 0], physicsClientId=c
        )
        w = self.wrist
        b = self.bottle
        g = w.grasp_height
        r_out = b.max_outer_radius
        finger_half = (0.01, 0.006, 0.025)
        gripper_vis = p.createVisualShapeArray(
            shapeTypes=[p.GEOM_BOX, p.GEOM_BOX, p.GEOM_BOX],
            halfExtents=[list(finger_half), list(finger_half), [0.03, 0.012, 0.012]],
            rgbaColors=[[0.3, 0.3, 0.3, 1], [0.3, 0.3, 0.3, 1], [0.2, 0.2, 0.2, 1]],
            visualFramePositions=[
                [0, r_out + finger_half[1], 0],
                [0, -(r_out + finger_half[1]), 0],
                [r_out + 0.03, 0, 0],
            ],
            physicsClientId=c,
        )
        bottle_vis = p.createVisualShape(
            p.GEOM_MESH,
            vertices=b.mesh()[0].tolist(),
            indices=b.mesh()[1].tolist(),
            rgbaColor=list(b.color),
            visualFramePosition=[0, 0, -g],
            physicsClientId=c,
        )
        mount_vis = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=0.02,
            length=0.12,
            rgbaColor=[0.15, 0.15, 0.15, 1],
            visualFrameOrientation=p.getQuaternionFromEuler([0, np.pi / 2, 0]),
            physicsClientId=c,
        )
        # Moving links need some collision shape for PyBullet to give them inertia; small
        # spheres at the pivot, filtered out of all contacts.
        link_col = p.createCollisionShape(p.GEOM_SPHERE, radius=0.005, physicsClientId=c)
        com = (0.0, 0.0, -g + 0.5 * b.rim_z)
        arm = r_out + 0.1
        # Link 0: the bottle on the revolute wrist; link 1: the gripper, fixed to it.
        wrist = p.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=mount_vis,
            basePosition=[w.pivot[0] + arm, w.pivot[1], w.pivot[2]],
            linkMasses=[b.empty_mass, 0.05],
            linkCollisionShapeIndices=[link_col, link_col],
            linkVisualShapeIndices=[bottle_vis, gripper_vis],
            linkPositions=[[-arm, 0, 0], [0, 0, 0]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[list(com), [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 1],
            linkJointTypes=[p.JOINT_REVOLUTE, p.JOINT_FIXED],
            linkJointAxis=[[1, 0, 0], [0, 0, 1]],
            physicsClientId=c,
        )
        if (table, cup, wrist) != (self.table_id, self.cup_id, self.wrist_id):
            raise RuntimeError(f"the client built bodies {table, cup, wrist}, not 0, 1, 2")
        p.changeDynamics(
            self.wrist_id,
            0,
            jointLowerLimit=w.lower_limit,
            jointUpperLimit=w.upper_limit,
            linearDamping=0.0,
            angularDamping=0.0,
            jointDamping=0.0,
            physicsClientId=c,
        )
        for link in (0, 1):
            p.setCollisionFilterGroupMask(self.wrist_id, link, 0, 0, physicsClientId=c)

    # ------------------------------------------------------------------ state
    def reset(self, angle: float = 0.0) -> Pose:
        """Put the wrist at ``angle`` rad, at rest, bottle empty. Returns the bottle pose."""
        self._set_joint(angle, 0.0)
        self._v_cmd = 0.0
        self.set_payload(0.0)
        return self.bottle_pose()

    def set_payload(self, mass_kg: float) -> None:
        """Set the liquid mass carried by the bottle, kg (the link mass follows its contents)."""
        self.payload_kg = max(0.0, float(mass_kg))

    def wrist_angle(self) -> float:
        """Wrist angle, rad (0 upright, positive toward pouring)."""
        return self._angle

    def wrist_velocity(self) -> float:
        """Wrist angular velocity, rad/s."""
        return self._velocity

    def bottle_pose_at(self, angle: float) -> Pose:
        """Pose of the bottle frame (outer bottom centre, axis +z) at a wrist angle."""
        rot = rot_x(angle)
        # pivot + rot @ (0, 0, -grasp_height), written out (called every substep).
        g = self.wrist.grasp_height
        px, py, pz = self.wrist.pivot
        pos = np.array([px, py + rot[2, 1] * g, pz - rot[2, 2] * g])
        return Pose(pos, rot)

    def bottle_pose(self) -> Pose:
        """Current pose of the bottle frame in the world."""
        return self.bottle_pose_at(self.wrist_angle())

    # ------------------------------------------------------------------ stepping
    def step(self, target_velocity: float, n_substeps: int) -> Poses:
        """Drive the wrist toward ``target_velocity`` (rad/s) for ``n_substeps`` substeps.

        The commanded speed is clipped to the wrist's maximum, ramps at most ``max_accel``, and is
        zeroed at a joint limit when it would push past it. The joint follows the command
        exactly: PyBullet's velocity motor does (to 1e-15 rad, ``tests/test_world.py`` steps
        both), since the torque it may use (``max_torque``, 10 N m) is several times what the
        full bottle needs (~1.3 N m against gravity, ~0.1 N m to accelerate), so the substeps
        are integrated here and the joint is set once per call.

        Returns:
            The bottle pose at the end of each substep.
        """
        w = self.wrist
        target = min(max(float(target_velocity), -w.max_speed), w.max_speed)
        angles = np.empty(n_substeps)
        dv = w.max_accel * self.substep
        angle, cmd = self._angle, self._velocity
        for k in range(n_substeps):
            self._v_cmd += min(max(target - self._v_cmd, -dv), dv)
            cmd = self._v_cmd
            if (angle >= w.upper_limit and cmd > 0) or (angle <= w.lower_limit and cmd < 0):
                cmd = 0.0
                self._v_cmd = 0.0
            angle += cmd * self.substep
            angles[k] = angle
        self._set_joint(angle, cmd)
        return self.bottle_poses_at(angles)

    def _step_motor(self, target_velocity: float, n_substeps: int) -> None:
        """:meth:`step` by PyBullet's velocity motor and its time stepping (the reference the
        tests hold :meth:`step` to)."""
        c = self._client()
        w = self.wrist
        target = min(max(float(target_velocity), -w.max_speed), w.max_speed)
        dv = w.max_accel * self.substep
        for _ in range(n_substeps):
            self._v_cmd += min(max(target - self._v_cmd, -dv), dv)
            angle = float(p.getJointState(self.wrist_id, 0, physicsClientId=c)[0])
            cmd = self._v_cmd
            if (angle >= w.upper_limit and cmd > 0) or (angle <= w.lower_limit and cmd < 0):
                cmd = 0.0
                self._v_cmd = 0.0
            p.setJointMotorControl2(
                self.wrist_id,
                0,
                p.VELOCITY_CONTROL,
                targetVelocity=cmd,
                force=w.max_torque,
                physicsClientId=c,
            )
            p.stepSimulation(physicsClientId=c)
        self._angle, self._velocity = (
            float(x) for x in p.getJointState(self.wrist_id, 0, physicsClientId=c)[:2]
        )

    def _set_joint(self, angle: float, velocity: float) -> None:
        self._angle, self._velocity = float(angle), float(velocity)

    def bottle_poses_at(self, angles: np.ndarray) -> Poses:
        """:meth:`bottle_pose_at` for several wrist angles (rad), at once."""
        c, s = np.cos(angles), np.sin(angles)
        rot = np.zeros((len(angles), 3, 3))
        rot[:, 0, 0] = 1.0
        rot[:, 1, 1], rot[:, 1, 2], rot[:, 2, 1], rot[:, 2, 2] = c, -s, s, c
        g = self.wrist.grasp_height
        pos = np.empty((len(angles), 3))
        pos[:] = self.wrist.pivot
        pos[:, 1] += s * g
        pos[:, 2] -= c * g
        return Poses(pos, rot)

    # ------------------------------------------------------------------ images
    def render(
        self,
        width: int,
        height: int,
        view: list[float],
        projection: list[float],
        light_direction: tuple[float, float, float] = LIGHT_DIRECTION,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render the rigid scene with TinyRenderer.

        Returns:
            rgb: (H, W, 3) uint8. depth: (H, W) float32 non-linear depth buffer in [0, 1].
            seg: (H, W) int32 body unique ids (-1 background).
        """
        c = self._client()
        _, _, rgba, depth, seg = p.getCameraImage(
            width,
            height,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=p.ER_TINY_RENDERER,
            lightDirection=list(light_direction),
            shadow=0,
            physicsClientId=c,
        )
        rgb = np.asarray(rgba, np.uint8).reshape(height, width, 4)[:, :, :3]
        depth = np.asarray(depth, np.float32).reshape(height, width)
        seg = np.asarray(seg, np.int32).reshape(height, width)
        return rgb, depth, seg

    @staticmethod
    def view_matrix(eye, target, up) -> list[float]:
        return list(p.computeViewMatrix(list(eye), list(target), list(up)))

    @staticmethod
    def projection_matrix(left, right, bottom, top, near, far) -> list[float]:
        return list(p.computeProjectionMatrix(left, right, bottom, top, near, far))

    def close(self) -> None:
        """Release the shared client's hold on this scene; safe to call twice."""
        if not getattr(self, "_closed", True):
            self._closed = True
            _HOST.release(self)
