"""The typed kinematic description a model file is read into: joints, bodies, frames, the tree.

:class:`Chain` (a fixed-base tree of :class:`Joint` and :class:`Body`, with every link's
:class:`Frame`) is what :func:`bgcrane.io.urdf.load_chain` and :mod:`bgcrane.io.mjcf` return and
the rigid-body code reads. This module's job is the records only: no file is read here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Body", "Chain", "Frame", "Joint"]


@dataclass(frozen=True)
class Joint:
    """A moving joint of the chain.

    Attributes:
        name: joint name in the URDF.
        type: ``'revolute'``, ``'continuous'`` or ``'prismatic'``.
        origin: pose of the joint frame in the frame of the moving parent body (the body of the
            previous moving joint, or the fixed base), shape (4, 4); the child body frame
            coincides with the joint frame at q = 0.
        axis: unit joint axis in the joint frame, shape (3,).
        lower, upper: position limits [rad or m], or None (continuous, or not given).
        effort: effort limit [N m or N], or None.
        velocity: velocity limit [rad/s or m/s], or None.
        mimic: ``(joint, multiplier, offset)`` of a URDF ``<mimic>``, or None. The joint is
            still an independent degree of freedom (as Pinocchio's URDF parser makes it);
            the coupling is recorded, not applied.
        damping: ``<dynamics damping>`` [N m s/rad or N s/m], recorded (the dynamics here
            have none; the MJCF comparison lists it).
    """

    name: str
    type: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    mimic: tuple[str, float, float] | None = None
    damping: float = 0.0

    @property
    def is_revolute(self) -> bool:
        """True for revolute and continuous joints."""
        return self.type != "prismatic"


@dataclass(frozen=True)
class Body:
    """The rigid body moved by one joint, with every fixed descendant link merged into it.

    Attributes:
        name: the URDF link that is the joint's child.
        mass_kg: total mass [kg] (zero for a massless frame).
        com_m: centre of mass in the body frame [m], shape (3,).
        inertia_com: rotational inertia about the COM in body axes [kg m^2], shape (3, 3).
        links: names of the URDF links merged into this body (its own first).
    """

    name: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com: np.ndarray
    links: tuple[str, ...]


@dataclass(frozen=True)
class Frame:
    """A URDF link frame, fixed to a body.

    Attributes:
        name: link name.
        body: index of the body it is fixed to, or -1 for the fixed base.
        placement: pose of the frame in that body's frame (or in the world), shape (4, 4).
    """

    name: str
    body: int
    placement: np.ndarray


@dataclass(frozen=True)
class Chain:
    """A fixed-base kinematic tree read from a URDF (a serial chain is the common case).

    Attributes:
        name: the robot name.
        path: the URDF file.
        joints: the moving joints in depth-first order (Pinocchio's), length n: a joint's
            parent body comes before it.
        bodies: ``bodies[i]`` is moved by ``joints[i]``, length n.
        frames: every URDF link by name (including the base and merged fixed links).
        base_link: the root link (its mass, if any, is welded to the world).
        parents: ``parents[i]`` is the body that joint i moves relative to (−1: the fixed
            base), length n; default (empty): a serial chain, ``parents[i] = i − 1``.
        base_body: the root link with every link welded to it merged in, in the root link's
            frame (ignored on a fixed base; the free-flyer body of
            :class:`bgcrane.rigid.floating.FloatingModel`), or None.
    """

    name: str
    path: str
    joints: tuple[Joint, ...]
    bodies: tuple[Body, ...]
    frames: dict[str, Frame] = field(default_factory=dict)
    base_link: str = ""
    parents: tuple[int, ...] = ()
    base_body: Body | None = None

    def __post_init__(self):
        if not self.parents:
            object.__setattr__(self, "parents", tuple(range(-1, len(self.joints) - 1)))
        if len(self.parents) != len(self.joints) or any(
            not -1 <= p < i for i, p in enumerate(self.parents)
        ):
            raise ValueError(f"parents {self.parents}: each must precede its joint")

    @property
    def is_serial(self) -> bool:
        """True when every joint moves relative to the previous one (no branch)."""
        return self.parents == tuple(range(-1, len(self.joints) - 1))

    @property
    def dof(self) -> int:
        """Number of degrees of freedom n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names from base to tip."""
        return tuple(j.name for j in self.joints)

    @property
    def leaf_frame(self) -> str:
        """The last URDF link fixed to the last body (the chain's tip frame)."""
        last = len(self.bodies) - 1
        names = [f.name for f in self.frames.values() if f.body == last]
        return names[-1]
