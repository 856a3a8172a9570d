"""The arm, its suction cup, the starfish, the seabed and the sample basket in pybullet.

One pybullet physics client (DIRECT mode) per instance. The world frame is NED (gravity
along +z); the arm's base is a fixed-base multibody teleported each step to the mount
point on the vehicle, whose pose comes in as an input and is interpolated across the
physics substeps (the fictitious forces of the vehicle's slow motion on the arm are
neglected). Joints are position- and
velocity-controlled motors tracking the arm controller's setpoints with a torque limit.
Each link gets buoyancy and quadratic drag; so does the starfish.

Suction: a fixed constraint (the study's "glue") is created only when the pump is on,
the cup touches the starfish, the cup axis is within ``align_tolerance`` of the
starfish's normal and the cup approaches slower than ``max_approach_speed``. The cup
lets go when the pump stops or when the load on the constraint exceeds the holding
force dP * pi r^2.

The wrench the arm exerts on the vehicle at the mount point is computed from the link
motions: F = sum_i (m_i g + F_buoyancy,i + F_drag,i - m_i a_i), M = sum_i r_i x F_i,
in the body frame. While the arm is stowed, braked and holds nothing, the physics is not
stepped (quiescent mode): the same static wrench is computed from the cached link
positions, rotated with the vehicle's attitude.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._pybullet import pb
from .arm_control import STOW, ArmGeometry
from .frames import rotation

__all__ = ["ArmPhysicsParams", "ArmPhysics"]


@dataclass(frozen=True)
class ArmPhysicsParams:
    """Arm, cup, target and basket (PHYSICS.md). SI units, NED world, FRD body."""

    l1: float = ArmGeometry.l1
    l2: float = ArmGeometry.l2
    radius1: float = 0.045
    radius2: float = 0.040
    m1: float = 4.0
    m2: float = 3.0
    cup_mass: float = 0.3
    cup_radius: float = 0.03
    cup_length: float = 0.05
    buoyancy_fraction: float = 0.6  # buoyancy of the links / their weight (in 1025 kg/m^3 water)
    base: tuple[float, float, float] = ArmGeometry.base
    max_torque: tuple[float, float, float] = (80.0, 80.0, 50.0)  # several times the wet gravity load
    q_min: tuple[float, float, float] = ArmGeometry.q_min
    q_max: tuple[float, float, float] = ArmGeometry.q_max
    drag_cd: float = 1.0
    holding_pressure: float = 50e3
    align_tolerance_deg: float = 15.0
    max_approach_speed: float = 0.10
    contact_distance: float = 0.015
    target_radius: float = 0.10
    target_thickness: float = 0.02
    target_mass: float = 0.3
    #: the starfish's density at the surface (1025 kg/m^3 water); its tissue, mostly water,
    #: compresses like the sea, so at depth its density scales with the water's and it keeps
    #: its small weight in water
    target_density: float = 1100.0
    target: tuple[float, float] = (30.0, 8.0)  # north, east on the seabed
    seafloor_depth: float = 6000.0
    #: tray floor centre, body frame: ahead of the hull and to starboard, where the arm
    #: reaches it with the forearm nearly level, so the cup (and the starfish) face down
    basket: tuple[float, float, float] = (1.25, 0.30, 0.55)
    basket_size: float = 0.25  # outer; the starfish (0.20 across) fits with 2 cm to spare each way
    time_step: float = 1.0 / 240.0
    #: braked, unchanged setpoints and joints at rest (< 1e-3 rad/s) for this many steps
    #: before the arm goes quiescent
    settle_steps: int = 3

    @property
    def holding_force(self) -> float:
        """Holding force of the cup, dP * pi r^2 (N)."""
        return self.holding_pressure * math.pi * self.cup_radius**2


def _quat(r: NDArray[np.float64]) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = r.tolist()  # plain floats: the same bits
    w = math.sqrt(max(0.0, 1 + m00 + m11 + m22)) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + m00 - m11 - m22)) / 2, m21 - m12)
    y = math.copysign(math.sqrt(max(0.0, 1 - m00 + m11 - m22)) / 2, m02 - m20)
    z = math.copysign(math.sqrt(max(0.0, 1 - m00 - m11 + m22)) / 2, m10 - m01)
    return [x, y, z, w]


class _Servo:
    """The joints' position servo over one step's substeps: the setpoint moving on at its rate."""

    __slots__ = ("q_des", "qd_des", "age", "h", "arm", "joints", "qd_list", "forces", "lo", "hi")

    def __init__(
        self, q_des: NDArray[np.float64], qd_des: NDArray[np.float64], age: float, h: float, arm: ArmPhysics
    ) -> None:
        self.q_des, self.qd_des, self.age, self.h, self.arm = q_des, qd_des, age, h, arm
        self.joints, self.qd_list, self.forces = [0, 1, 2], qd_des.tolist(), list(arm.params.max_torque)
        self.lo, self.hi = arm._q_lo, arm._q_hi

    def command(self, k: int) -> None:
        """Command the joints for substep ``k`` (np.clip's result, the same bits, without its dispatch)."""
        q = self.q_des + self.qd_des * (self.age + (k + 1) * self.h)
        target = np.minimum(np.maximum(q, self.lo), self.hi)
        pb.setJointMotorControlArray(
            self.arm.arm,
            self.joints,
            pb.POSITION_CONTROL,
            targetPositions=target.tolist(),
            targetVelocities=self.qd_list,
            forces=self.forces,
            positionGains=_KP,
            velocityGains=_KD,
            physicsClientId=self.arm.cid,
        )


#: the joints' servo gains (pybullet's position control)
_KP, _KD = [0.3] * 3, [1.0] * 3


@dataclass
class ArmPhysics:
    """The pybullet scene of one arm."""

    params: ArmPhysicsParams = field(default_factory=ArmPhysicsParams)
    q0: tuple[float, float, float] = STOW

    def __post_init__(self) -> None:
        p = self.params
        # the parameters' vectors, made once (the substeps use them a few hundred times a second)
        self._base_vec, self._basket_vec = np.array(p.base), np.array(p.basket)
        self._q_lo, self._q_hi = np.array(p.q_min, dtype=float), np.array(p.q_max, dtype=float)
        self.cid = pb.connect(pb.DIRECT)
        c = self.cid
        pb.setGravity(0, 0, 9.81, physicsClientId=c)
        pb.setTimeStep(p.time_step, physicsClientId=c)
        # the overlapping pairs sorted: the contacts are solved in an order that depends on the
        # world as it is, not on its history, so a world restored from a checkpoint goes on as
        # the one it was saved from
        pb.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=c)
        self._build_arm()
        self._build_scene()
        self.rho = 1025.0
        self.g = 9.81
        self.pose = np.zeros(6)
        self.constraint: int | None = None
        #: the suction conditions at the last check (touching, aligned, slow, speed)
        self.last_check: dict[str, float | bool] = {}
        self.grasped = False
        self.quiescent = False
        self._settled_steps = 0
        self._q_des_prev: NDArray[np.float64] | None = None
        self._sleep: dict[str, Any] = {}
        self._quiet_pose: tuple[float, ...] | None = None
        self.wrench = np.zeros(6)
        self.place(np.zeros(6))

    # -- its state: a checkpoint of the world ------------------------------------------------

    #: the physics server's handles: made again by building the world again
    _HANDLES = ("cid", "arm", "seabed", "target", "basket", "lid", "constraint")

    def __getstate__(self) -> dict[str, Any]:
        """Return the arm's state: its Python side and the pybullet world, as Bullet's file bytes.

        Bullet's snapshot (``saveBullet``) holds the bodies' poses and velocities, the joints
        and the contact manifolds (with their warm-starting data); the suction constraint
        is not in it, and is made again on restore.
        """
        state = {k: v for k, v in vars(self).items() if k not in self._HANDLES}
        state["_held"] = self.constraint is not None
        with tempfile.TemporaryDirectory(prefix="cosim-arm-") as tmp:
            path = Path(tmp) / "world.bullet"
            pb.saveBullet(str(path), physicsClientId=self.cid)
            state["_world"] = path.read_bytes()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Build the world again as it was first built, then load the snapshot into it."""
        state = dict(state)
        world, held = state.pop("_world"), state.pop("_held")
        self.params, self.q0 = state["params"], state["q0"]
        self.__post_init__()
        vars(self).update(state)
        # the world's pairs as they were (the lid closed on the starfish, the cup holding it)
        # before the snapshot goes in, so that its contacts find their pairs again
        if self.lid_closed:
            pb.setCollisionFilterPair(self.lid, self.target, -1, -1, 1, physicsClientId=self.cid)
        if held:
            self._glue()
        with tempfile.TemporaryDirectory(prefix="cosim-arm-") as tmp:
            path = Path(tmp) / "world.bullet"
            path.write_bytes(world)
            # Bullet restores a contact manifold into a pair the new world already has: the bodies
            # go where they were, their pairs are found, then the snapshot (contacts included)
            pb.restoreState(fileName=str(path), physicsClientId=self.cid)
            pb.performCollisionDetection(physicsClientId=self.cid)
            pb.restoreState(fileName=str(path), physicsClientId=self.cid)

    # -- scene ----------------------------------------------------------------------------
    def _build_arm(self) -> None:
        p, c = self.params, self.cid
        col1 = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=p.radius1, height=p.l1, physicsClientId=c)
        col2 = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=p.radius2, height=p.l2, physicsClientId=c)
        cup = pb.createCollisionShape(
            pb.GEOM_CYLINDER,
            radius=p.cup_radius,
            height=p.cup_length,
            collisionFramePosition=[0, 0, p.cup_length / 2],
            physicsClientId=c,
        )
        # links along their local x: a cylinder's axis is z, so turn it onto x
        onto_x = pb.getQuaternionFromEuler([0, math.pi / 2, 0])
        self.link_masses = [0.5, p.m1, p.m2, p.cup_mass]  # shoulder yaw housing, upper arm, forearm, cup
        self.link_volumes = [p.buoyancy_fraction * m / 1025.0 for m in self.link_masses]
        self.link_areas = [0.01, 2 * p.radius1 * p.l1, 2 * p.radius2 * p.l2, math.pi * p.cup_radius**2]
        self._areas = np.array(self.link_areas)[:, None]
        self._volumes = np.array(self.link_volumes)
        sphere = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.05, physicsClientId=c)
        self.arm = pb.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            linkMasses=self.link_masses,
            linkCollisionShapeIndices=[sphere, col1, col2, cup],
            linkVisualShapeIndices=[-1, -1, -1, -1],
            linkPositions=[[0, 0, 0], [0, 0, 0], [p.l1, 0, 0], [p.l2, 0, 0]],
            linkOrientations=[[0, 0, 0, 1]] * 4,
            linkInertialFramePositions=[
                [0, 0, 0],
                [p.l1 / 2, 0, 0],
                [p.l2 / 2, 0, 0],
                [0, 0, p.cup_length / 2],
            ],
            linkInertialFrameOrientations=[[0, 0, 0, 1], onto_x, onto_x, [0, 0, 0, 1]],
            linkParentIndices=[0, 1, 2, 3],
            linkJointTypes=[pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE, pb.JOINT_FIXED],
            linkJointAxis=[[0, 0, 1], [0, -1, 0], [0, -1, 0], [1, 0, 0]],
            useMaximalCoordinates=False,
            physicsClientId=c,
        )
        for j in range(4):
            pb.changeDynamics(
                self.arm,
                j,
                linearDamping=0.0,
                angularDamping=0.0,
                activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=c,
            )
        for j in range(3):  # the joint stops
            pb.changeDynamics(
                self.arm, j, jointLowerLimit=p.q_min[j], jointUpperLimit=p.q_max[j], physicsClientId=c
            )
        # only the cup collides: the arm's own links would otherwise touch the vehicle-fixed
        # basket and each other at the joints
        for j in range(3):
            pb.setCollisionFilterGroupMask(self.arm, j, 0, 0, physicsClientId=c)
        for j, q in enumerate(self.q0):
            pb.resetJointState(self.arm, j, q, physicsClientId=c)

    def _build_scene(self) -> None:
        p, c = self.params, self.cid
        ground = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[500, 500, 1.0], physicsClientId=c)
        self.seabed = pb.createMultiBody(
            0.0, ground, basePosition=[0, 0, p.seafloor_depth + 1.0], physicsClientId=c
        )
        disc = pb.createCollisionShape(
            pb.GEOM_CYLINDER, radius=p.target_radius, height=p.target_thickness, physicsClientId=c
        )
        self.target = pb.createMultiBody(
            p.target_mass,
            disc,
            basePosition=[p.target[0], p.target[1], p.seafloor_depth - p.target_thickness / 2],
            physicsClientId=c,
        )
        # never asleep: Bullet's snapshot does not hold a body's sleep, so a world restored from a
        # checkpoint would wake a starfish that slept in the basket (bullet3#3993)
        pb.changeDynamics(
            self.target,
            -1,
            lateralFriction=0.8,
            activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=c,
        )
        s, h = p.basket_size / 2, 0.06
        shapes = [[s, s, 0.005], [0.005, s, h], [0.005, s, h], [s, 0.005, h], [s, 0.005, h]]
        offsets = [[0, 0, 0.005], [s, 0, -h], [-s, 0, -h], [0, s, -h], [0, -s, -h]]
        cols = [pb.createCollisionShape(pb.GEOM_BOX, halfExtents=e, physicsClientId=c) for e in shapes]
        self.basket = pb.createMultiBody(
            0.0,
            -1,
            linkMasses=[0.0] * 5,
            linkCollisionShapeIndices=cols,
            linkVisualShapeIndices=[-1] * 5,
            linkPositions=offsets,
            linkOrientations=[[0, 0, 0, 1]] * 5,
            linkInertialFramePositions=[[0, 0, 0]] * 5,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 5,
            linkParentIndices=[0] * 5,
            linkJointTypes=[pb.JOINT_FIXED] * 5,
            linkJointAxis=[[0, 0, 1]] * 5,
            physicsClientId=c,
        )
        for j in range(-1, 5):  # a rubber-lined tray: the starfish stays where it is put
            pb.changeDynamics(self.basket, j, lateralFriction=1.0, restitution=0.0, physicsClientId=c)
        # its lid, on the top of the walls: open (no contact with the starfish) until the
        # starfish lies in the tray and the cup is out; then it closes, as a sample box's
        # door does, so the nearly weightless starfish (0.2 N in water) stays in when the
        # vehicle pitches and heaves
        lid = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[s, s, 0.005], physicsClientId=c)
        self.lid = pb.createMultiBody(0.0, lid, physicsClientId=c)
        self._lid_offset = np.array([0.0, 0.0, -2 * h - 0.005])
        pb.setCollisionFilterPair(self.lid, self.target, -1, -1, 0, physicsClientId=c)
        pb.setCollisionFilterPair(self.lid, self.arm, -1, 3, 0, physicsClientId=c)
        self.lid_closed = False

    def place_target(self, north: float, east: float) -> None:
        """Put the starfish on the seabed at (north, east), at rest (only while not held)."""
        p = self.params
        if self.grasped:
            raise RuntimeError("the starfish is held by the cup; it cannot be moved")
        z = p.seafloor_depth - p.target_thickness / 2
        # the seabed's 1 km square is centred under it (the vehicle may land km from the origin)
        bed = [north, east, p.seafloor_depth + 1.0]
        pb.resetBasePositionAndOrientation(self.seabed, bed, [0, 0, 0, 1], physicsClientId=self.cid)
        pb.resetBasePositionAndOrientation(
            self.target, [north, east, z], [0, 0, 0, 1], physicsClientId=self.cid
        )
        pb.resetBaseVelocity(self.target, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)
        if self.quiescent and not self._sleep["in_basket"]:
            self._sleep["object"] = np.array([north, east, z])
            self._sleep["object_t"] = (north, east, z)

    def close(self) -> None:
        """Disconnect the physics client."""
        if self.cid is not None and self.cid >= 0:
            try:
                pb.disconnect(self.cid)
            finally:
                self.cid = -1

    # -- frames ---------------------------------------------------------------------------
    def place(self, pose: NDArray[np.float64]) -> None:
        """Move the arm base and the basket with the vehicle (pose x, y, z, phi, theta, psi)."""
        c = self.cid
        self.pose = np.array(pose, dtype=float)
        r = rotation(*self.pose[3:])
        self.r_body = r
        base = self.pose[:3] + r @ self._base_vec
        q = _quat(r)
        pb.resetBasePositionAndOrientation(self.arm, base.tolist(), q, physicsClientId=c)
        basket = self.pose[:3] + r @ self._basket_vec
        pb.resetBasePositionAndOrientation(self.basket, basket.tolist(), q, physicsClientId=c)
        lid = basket + r @ self._lid_offset
        pb.resetBasePositionAndOrientation(self.lid, lid.tolist(), q, physicsClientId=c)
        self.mount = base

    def to_body(self, world_point: NDArray[np.float64]) -> NDArray[np.float64]:
        """Express a world (NED) point in the vehicle body frame."""
        self._sync()
        return self.r_body.T @ (np.asarray(world_point) - self.pose[:3])

    # -- state ----------------------------------------------------------------------------
    def joints(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Joint angles, rates and applied motor torques."""
        if self.quiescent:
            return self._sleep["joints"]
        st = pb.getJointStates(self.arm, [0, 1, 2], physicsClientId=self.cid)
        return (np.array([s[0] for s in st]), np.array([s[1] for s in st]), np.array([s[3] for s in st]))

    def cup_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position of the cup's face and its axis (unit vector).

        The cup sits at the wrist at right angles to the forearm (along the forearm's
        local z): with the forearm level it points straight down. With no wrist joint,
        that is what lets the 3-DOF arm on the paper's elbow branch meet the seabed
        square on.
        """
        self._sync()
        if self.quiescent:
            s = self._sleep
            return self.pose[:3] + self.r_body @ s["face"], self.r_body @ s["axis"]
        ls = pb.getLinkState(self.arm, 3, computeForwardKinematics=True, physicsClientId=self.cid)
        pos, orn = np.array(ls[4]), ls[5]
        axis = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
        return pos + axis * self.params.cup_length, axis

    def object_pose(self) -> NDArray[np.float64]:
        """World position of the starfish."""
        self._sync()
        if self.quiescent:
            s = self._sleep
            return self.pose[:3] + self.r_body @ s["object"] if s["in_basket"] else s["object"].copy()
        return np.array(pb.getBasePositionAndOrientation(self.target, physicsClientId=self.cid)[0])

    def _close_lid(self) -> None:
        """Close the lid once the starfish lies free in the tray and the cup is above the lid."""
        if not self.in_basket():
            return
        face, _ = self.cup_pose()
        lid_z = (np.array(self.params.basket) + self._lid_offset)[2]
        if self.to_body(face)[2] < lid_z - 0.03:
            pb.setCollisionFilterPair(self.lid, self.target, -1, -1, 1, physicsClientId=self.cid)
            self.lid_closed = True

    def _in_tray(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """Return a free starfish's position and orientation in the body frame (None unless in the tray)."""
        if self.grasped or not self.in_basket():
            return None
        pos, orn = pb.getBasePositionAndOrientation(self.target, physicsClientId=self.cid)
        rel = self.r_body.T @ (np.array(pos) - self.pose[:3])
        r_obj = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return rel, self.r_body.T @ r_obj

    def _carry(self, rel: NDArray[np.float64], r_rel: NDArray[np.float64]) -> None:
        """Put the starfish where the vehicle's move took the tray (same place in the body frame)."""
        pos = self.pose[:3] + self.r_body @ rel
        orn = _quat(self.r_body @ r_rel)
        pb.resetBasePositionAndOrientation(self.target, pos.tolist(), orn, physicsClientId=self.cid)

    def in_basket(self) -> bool:
        """Whether the starfish is free (not held) inside the basket's walls."""
        self._sync()
        if self.grasped:
            return False
        p = self.params
        rel = self.to_body(self.object_pose()) - self._basket_vec
        s = p.basket_size / 2
        return bool(abs(rel[0]) < s and abs(rel[1]) < s and -0.12 < rel[2] < 0.02)

    def _link_states(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        ls = pb.getLinkStates(self.arm, [0, 1, 2, 3], computeLinkVelocity=True, physicsClientId=self.cid)
        return np.array([s[0] for s in ls]), np.array([s[6] for s in ls])

    # -- forces ---------------------------------------------------------------------------
    def _fluid_forces(self, vel: NDArray[np.float64]) -> NDArray[np.float64]:
        """Buoyancy and quadratic drag on each link (4 x 3, world frame)."""
        speed = np.sqrt(np.add.reduce(vel * vel, axis=1, keepdims=True))  # np.linalg.norm's sum, its bits
        drag = -0.5 * self.rho * self.params.drag_cd * self._areas * speed * vel
        drag[:, 2] -= self.rho * self.g * self._volumes
        return drag

    def _object_forces(self) -> NDArray[np.float64]:
        p = self.params
        vol = p.target_mass / (p.target_density * self.rho / 1025.0)
        v = np.array(pb.getBaseVelocity(self.target, physicsClientId=self.cid)[0])
        area = math.pi * p.target_radius**2
        return (
            np.array([0.0, 0.0, -self.rho * vol * self.g])
            - 0.5 * self.rho * 1.2 * area * math.sqrt(v.dot(v)) * v
        )

    def _wrench(
        self, pos: NDArray[np.float64], ext: NDArray[np.float64], acc: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Wrench on the vehicle about its body origin, body frame.

        The arm's free body: each link's weight, buoyancy and drag less its inertial force,
        the contact forces on the cup (pressing on the seabed or the starfish) and, while
        the starfish is held, the constraint's reaction (its weight in water, drag and
        inertia, as pybullet transmits them to the cup).
        """
        c = self.cid
        g = np.array([0.0, 0.0, self.g])
        f_total = np.zeros(3)
        m_total = np.zeros(3)
        for i, m in enumerate(self.link_masses):
            f = m * g + ext[i] - m * acc[i]
            f_total += f
            m_total += np.cross(pos[i] - self.mount, f)
        for cp in pb.getContactPoints(bodyA=self.arm, linkIndexA=3, physicsClientId=c):
            f = cp[9] * np.array(cp[7])  # normal force along the normal on B (towards A)
            f_total += f
            m_total += np.cross(np.array(cp[5]) - self.mount, f)
        if self.constraint is not None:
            f = np.array(pb.getConstraintState(self.constraint, physicsClientId=c)[:3])
            f_total += f
            m_total += np.cross(self.object_pose() - self.mount, f)
        rt = self.r_body.T
        m_mount = rt @ m_total
        # the moment about the vehicle's body origin
        m_origin = m_mount + np.cross(np.array(self.params.base), rt @ f_total)
        return np.concatenate([rt @ f_total, m_origin])

    # -- suction --------------------------------------------------------------------------
    def _suction(self, on: bool) -> None:
        p, c = self.params, self.cid
        if self.constraint is not None:
            if not on or self._load() > p.holding_force:
                pb.removeConstraint(self.constraint, physicsClientId=c)
                pb.setCollisionFilterPair(self.arm, self.target, 3, -1, 1, physicsClientId=c)
                self.constraint = None
                self.grasped = False
            return
        if not on:
            return
        face, axis = self.cup_pose()
        obj = self.object_pose()
        # the disc's top face centre and its normal (up: -z in NED, turned with the disc)
        orn = pb.getBasePositionAndOrientation(self.target, physicsClientId=c)[1]
        normal = -np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)[:, 2]
        top = obj + normal * p.target_thickness / 2
        rel = face - top
        lateral = float(np.linalg.norm(rel - (rel @ normal) * normal))
        touching = (
            abs(float(rel @ normal)) <= p.contact_distance and lateral <= p.target_radius - p.cup_radius
        )
        aligned = float(axis @ -normal) >= math.cos(math.radians(p.align_tolerance_deg))
        ls = pb.getLinkState(self.arm, 3, computeLinkVelocity=True, physicsClientId=c)
        v_rel = np.array(ls[6]) - np.array(pb.getBaseVelocity(self.target, physicsClientId=c)[0])
        speed = float(np.linalg.norm(v_rel))
        slow = speed <= p.max_approach_speed
        self.last_check = {"touching": touching, "aligned": aligned, "slow": slow, "speed": speed}
        if touching and aligned and slow:
            self._glue()

    def _glue(self) -> None:
        """Hold the starfish: the suction's fixed constraint, the cup and starfish one body."""
        p, c = self.params, self.cid
        # the suction draws the starfish onto the face: its top on the cup face, its normal
        # along the cup axis (the parent frame is the cup's centre of mass)
        self.constraint = pb.createConstraint(
            self.arm,
            3,
            self.target,
            -1,
            pb.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, (p.cup_length + p.target_thickness) / 2],
            [0, 0, 0],
            physicsClientId=c,
        )
        pb.changeConstraint(self.constraint, maxForce=2 * p.holding_force, physicsClientId=c)
        # held, the starfish and cup are one body: their contact would fight the constraint
        pb.setCollisionFilterPair(self.arm, self.target, 3, -1, 0, physicsClientId=c)
        self.grasped = True

    def _load(self) -> float:
        """Tensile load on the cup (N).

        The constraint's reaction (world frame, the force the starfish transmits to the
        cup) along the cup axis. Pressing the starfish against the seabed is compression
        and does not count; weight in water, drag and a pull from anything holding the
        starfish down do.
        """
        st = pb.getConstraintState(self.constraint, physicsClientId=self.cid)
        _, axis = self.cup_pose()
        return max(0.0, float(np.asarray(st[:3]) @ axis))

    # -- quiescent mode -------------------------------------------------------------------
    def _fall_asleep(self, q_des: NDArray[np.float64], raw: tuple[float, ...]) -> None:
        """Cache what the braked arm's outputs and static wrench need, in the body frame."""
        pos, _ = self._link_states()
        r = np.array([self.to_body(x) for x in pos])
        m, v = np.array(self.link_masses), np.array(self.link_volumes)
        face, axis = self.cup_pose()
        obj = self.object_pose()
        in_basket = self.in_basket()
        self._sleep = {
            "q_des_raw": raw,
            "joints": self.joints(),
            "m": float(m.sum()),
            "v": float(v.sum()),
            "m_r": (m @ r).tolist(),
            "v_r": (v @ r).tolist(),
            "face": self.to_body(face),
            "axis": self.r_body.T @ axis,
            "object": self.to_body(obj) if in_basket else obj,
            "in_basket": in_basket,
        }
        self._sleep["face_t"] = tuple(self._sleep["face"].tolist())
        self._sleep["object_t"] = tuple(self._sleep["object"].tolist())
        self.quiescent = True

    def sleeping_through(self, q_des: tuple[float, ...], qd_des: tuple[float, ...], suction: bool) -> bool:
        """Whether a step with these commands keeps the arm quiescent (no physics to run)."""
        return self.quiescent and not suction and not any(qd_des) and q_des == self._sleep["q_des_raw"]

    def quiet_step(
        self, pose: tuple[float, ...], rho: float, g: float
    ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Do a quiescent step in plain floats: cup face and starfish (world), starfish (body), wrench.

        The same numbers as :meth:`step` + :meth:`cup_pose` / :meth:`object_pose` /
        :meth:`_quiet_wrench` while asleep (tested equal), at a fraction of the cost: this
        is what a stowed arm costs per step during the whole descent.
        """
        x, y, z, phi, theta, psi = pose
        cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                                  math.cos(psi), math.sin(psi))  # fmt: skip
        r = (
            (ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
            (ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
            (-st, sf * ct, cf * ct),
        )
        s = self._sleep
        fx, fy, fz = s["face_t"]
        ee = (x + r[0][0] * fx + r[0][1] * fy + r[0][2] * fz,
              y + r[1][0] * fx + r[1][1] * fy + r[1][2] * fz,
              z + r[2][0] * fx + r[2][1] * fy + r[2][2] * fz)  # fmt: skip
        if s["in_basket"]:
            ob = s["object_t"]
            obj = (x + r[0][0] * ob[0] + r[0][1] * ob[1] + r[0][2] * ob[2],
                   y + r[1][0] * ob[0] + r[1][1] * ob[1] + r[1][2] * ob[2],
                   z + r[2][0] * ob[0] + r[2][1] * ob[1] + r[2][2] * ob[2])  # fmt: skip
        else:
            obj = s["object_t"]
            dx, dy, dz = obj[0] - x, obj[1] - y, obj[2] - z
            ob = (r[0][0] * dx + r[1][0] * dy + r[2][0] * dz,
                  r[0][1] * dx + r[1][1] * dy + r[2][1] * dz,
                  r[0][2] * dx + r[1][2] * dy + r[2][2] * dz)  # fmt: skip
        cx, cy, cz = r[2]
        k = g * (s["m"] - rho * s["v"])
        mx, my, mz = s["m_r"]
        vx, vy, vz = s["v_r"]
        sx, sy, sz = g * (mx - rho * vx), g * (my - rho * vy), g * (mz - rho * vz)
        wrench = (k * cx, k * cy, k * cz, sy * cz - sz * cy, sz * cx - sx * cz, sx * cy - sy * cx)
        self._quiet_pose = pose  # the arrays follow when something needs them (see _sync)
        self.rho, self.g = rho, g
        return ee, obj, ob, wrench

    def _sync(self) -> None:
        """Bring the array state up to the last quiet_step's pose."""
        pose = getattr(self, "_quiet_pose", None)
        if pose is not None:
            self._quiet_pose = None
            self.pose = np.array(pose, dtype=float)
            self.r_body = rotation(*self.pose[3:])
            self.wrench = self._quiet_wrench()

    def _quiet_wrench(self) -> NDArray[np.float64]:
        """Compute the static wrench: weight less buoyancy of each link, along world down.

        F = g (sum m - rho sum V) c and M = g (sum m r - rho sum V r) x c, with c = R^T e_z.
        """
        s, (cx, cy, cz) = self._sleep, self.r_body[2].tolist()
        g, rho = self.g, self.rho
        k = g * (s["m"] - rho * s["v"])
        sx, sy, sz = (g * (a - rho * b) for a, b in zip(s["m_r"], s["v_r"], strict=True))
        return np.array([k * cx, k * cy, k * cz, sy * cz - sz * cy, sz * cx - sx * cz, sx * cy - sy * cx])

    def _wake(self, pose: NDArray[np.float64]) -> None:
        """Leave quiescent mode: the arm and basket to the vehicle, a basketed starfish with them."""
        s = self._sleep
        self.quiescent = False
        self._settled_steps = 0
        self.place(pose)
        if s["in_basket"]:
            orn = pb.getBasePositionAndOrientation(self.target, physicsClientId=self.cid)[1]
            world = self.pose[:3] + self.r_body @ s["object"]
            pb.resetBasePositionAndOrientation(self.target, world.tolist(), orn, physicsClientId=self.cid)
            pb.resetBaseVelocity(self.target, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)

    # -- stepping -------------------------------------------------------------------------
    def step(
        self,
        dt: float,
        q_des: NDArray[np.float64],
        qd_des: NDArray[np.float64],
        suction: bool,
        pose: NDArray[np.float64],
        rho: float,
        g: float,
        setpoint_age: float = 0.0,
    ) -> None:
        """Advance ``dt`` seconds: move with the vehicle, track the setpoints, apply the fluid.

        ``setpoint_age`` is how long before the start of the step the setpoint (``q_des``,
        ``qd_des``) held; the servo tracks ``q_des + qd_des (t - t_setpoint)``.
        """
        p = self.params
        self._sync()
        self.rho, self.g = rho, g
        if self.quiescent:
            raw = tuple(map(float, q_des))
            if not suction and not any(qd_des) and raw == self._sleep["q_des_raw"]:
                self.pose = np.array(pose, dtype=float)
                self.r_body = rotation(*self.pose[3:])
                self.wrench = self._quiet_wrench()
                return
            self._wake(pose)
        raw = tuple(map(float, q_des))
        q_des = np.clip(np.asarray(q_des, dtype=float), p.q_min, p.q_max)
        qd_des = np.asarray(qd_des, dtype=float)
        start, end = self.pose.copy(), np.array(pose, dtype=float)
        move = end - start
        move[3:] = (move[3:] + math.pi) % (2 * math.pi) - math.pi
        if np.abs(move[:3]).max() > 1.0:  # a reset, not a motion: jump
            start, move = end, np.zeros(6)
        if self._settles(q_des, qd_des, suction):
            tray = self._in_tray()
            self.place(end)
            if tray is not None:
                self._carry(*tray)
            self._fall_asleep(q_des, raw)
            self.wrench = self._quiet_wrench()
            return
        n = max(1, round(dt / p.time_step))
        h = dt / n
        servo = _Servo(q_des, qd_des, setpoint_age, h, self)
        acc = np.zeros((4, 3))
        pos_new = v_new = None
        for k in range(n):
            pos_new, v_new, acc = self._substep(servo, k, start + move * ((k + 1) / n), suction)
        assert pos_new is not None and v_new is not None
        self.wrench = self._wrench(pos_new, self._fluid_forces(v_new), acc)

    def _settles(self, q_des: NDArray[np.float64], qd_des: NDArray[np.float64], suction: bool) -> bool:
        """Count the steps the braked arm has held still; whether it has held long enough to sleep."""
        braked = not suction and not self.grasped and not qd_des.any()
        _, qd, _ = self.joints()
        settled = braked and self._q_des_prev is not None and np.array_equal(q_des, self._q_des_prev)
        settled = settled and float(np.max(np.abs(qd))) < 1e-3
        self._q_des_prev = q_des.copy()
        self._settled_steps = self._settled_steps + 1 if settled else 0
        return self._settled_steps > self.params.settle_steps

    def _substep(
        self, servo: _Servo, k: int, pose: NDArray[np.float64], suction: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """One physics substep, the mount at ``pose``; return the links' positions, rates, accelerations."""
        p, c = self.params, self.cid
        # the setpoint moves on at qd_des from the time it held through the substeps, so
        # the joint travels smoothly (and its measured rate is the real one) instead of
        # jumping to each new setpoint and stopping
        servo.command(k)
        # the mount moves with the vehicle a substep at a time: a glued starfish follows
        # smoothly instead of being jerked once per communication step; a starfish lying
        # in the tray moves with it, as the arm does (the vehicle frame's fictitious forces
        # neglected for both): a floor teleported under a resting body only pushes it by
        # its penetration, and a vehicle pitching nose-up as the arm folded (the tray rising
        # at 5 cm/s) drove the starfish through the 1 cm floor (seed 11 of c54af15: failure
        # 103 in stow; docs/robustness.md)
        tray = self._in_tray()
        self.place(pose)
        if tray is not None:
            self._carry(*tray)
        pos, vel = self._link_states()
        ext = self._fluid_forces(vel).tolist()
        at = pos.tolist()
        for i in range(4):
            pb.applyExternalForce(self.arm, i, ext[i], at[i], pb.WORLD_FRAME, physicsClientId=c)
        pb.applyExternalForce(
            self.target,
            -1,
            self._object_forces().tolist(),
            self.object_pose().tolist(),
            pb.WORLD_FRAME,
            physicsClientId=c,
        )
        pb.stepSimulation(physicsClientId=c)
        self._suction(suction)
        if not self.lid_closed and not self.grasped:
            self._close_lid()
        pos_new, v_new = self._link_states()
        return pos_new, v_new, (v_new - vel) / p.time_step
