"""Pinocchio's rigid solution of an MJCF with loop-closure equalities (issue 39).

:class:`PinocchioLoops` loads the file with Pinocchio's own MJCF parser and its constraints
(``pin.buildModelAndConstraintsFromMJCF``; each ``PointAnchorConstraintModel`` (connect) and
``FrameAnchorConstraintModel`` (weld) turned into a ``RigidConstraintModel`` of type
``CONTACT_3D`` or ``CONTACT_6D``, ``LOCAL`` frame, by ``pin.convertToRigidConstraintModel``),
and answers in bgcrane's conventions: vectors in the file's depth-first joint order (MuJoCo's
qpos order; joints matched by name), SI units.

What Pinocchio 4.1's MJCF parser does, probed (``tests/test_loop_engines.py`` holds each fact):

* it ignores ``<option gravity>``: the adapter sets ``model.gravity`` from the file (read with
  lxml, :func:`.loop_reading.read_loop_file`; MuJoCo's default 0 0 −9.81 when absent);
* the root body, fixed to the world, is merged into the universe, and a ``<site>`` on it is not
  made a frame: an equality written with such a site gets a placement read from memory
  Pinocchio never set (all zeros, another file's placement, or a segmentation fault, from one
  run to the next). So the adapter never gives Pinocchio a site equality: it hands the parser a
  copy of the file (in a temporary directory) with each ``<connect site1 site2>`` written as
  ``<connect body1 body2 anchor>`` (anchor = site1's position in its body) and each ``<weld
  site1 site2>`` as ``<weld body1 body2 anchor>`` (anchor = site2's position in its body; the
  relative pose at qpos = 0 is kept, which is the sites' coinciding frames when the file is
  assembled, as it must be: checked; Pinocchio honours a weld's anchor), and says so in
  :attr:`LoopsReading.notes`. Equalities written with bodies, the root body's included, are
  loaded right;
* the constraints come back as two lists (points, then frames), their names dropped: the
  adapter matches them to the file's ``<equality>`` children by kind and joints, in order;
* ``solref`` and ``solimp`` are ignored (the constraints are rigid), and so is ``name``;
* Pinocchio's positional error of a constraint is ``−c1Mc2.translation`` (3D) or
  ``−log6(c1Mc2)`` (6D, linear then angular), its derivative at zero error is the constraint
  Jacobian (``contact_placement_error`` holds the same after ``constraintDynamics``; it is not
  filled by ``calc``), and ``getConstraintsJacobian`` reads the constraint data, so ``calc``
  must run first at the same configuration;
* ``constraintDynamics`` solves M q̈ + h = τ + Jᵀλ, J q̈ = −J̇v with ``data.lambda_c`` = λ;
  the default ``ProximalSettings`` (μ = 0) returns NaN when J loses rank, which a planar loop
  closed by a 3D or 6D constraint always does (the out-of-plane rows are zero): see
  :data:`PROX_MU`.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from bgcrane.errors import EngineError, ModelFileError
from bgcrane.io.xmlfile import parse_xml_safely

from .loop_reading import ConstraintReading, JointReading, LoopsReading, read_loop_file

__all__ = [
    "PROX_ACCURACY",
    "PROX_MAX_ITER",
    "PROX_MU",
    "PinocchioLoopDynamics",
    "PinocchioLoops",
]

#: Proximal regularisation μ of ``pin.ProximalSettings``. Measured on the planar four-bar
#: closed by a connect (rank 2 of 3 rows) and by a weld (rank 3 of 6), 200 random consistent
#: states each (``tests/test_loop_engines.py::test_dynamics_equal_an_independent_kkt``): q̈
#: within 2.3e-13 (connect) and 2.6e-13 (weld) of the min-norm KKT solution computed with
#: numpy's SVD (relative to max |q̈|), Jᵀλ within 4.0e-15 and 4.3e-15, in 3 iterations; on the
#: four-bar at rest any μ from 1e-14 to 1e-6 gives the same to 5e-12; μ = 0 gives NaN.
#: 1e-10 sits in the middle of that range.
PROX_MU = 1e-10
#: Iterations run. Pinocchio 4.1's stopping test never fires on a redundant set (a planar
#: loop's out-of-plane rows): its ``absolute_residual`` stays at the rows' inconsistency (7.8
#: on the crane with cylinder bodies, forces ~1 MN) whatever the iterations, while q̈ has
#: converged to 3e-15 of the min-norm KKT solution after 3 (μ = 1e-10; 10 at μ = 1e-6,
#: measured). So the iterations are a fixed count, and reaching it is not a failure: the
#: stage's comparison with bgcrane's own solve is the check.
PROX_MAX_ITER = 10
#: Absolute and relative accuracy asked of the proximal iterations.
PROX_ACCURACY = 1e-14

#: Largest distance [m] (and rotation-matrix entry difference) between the two sites of a site
#: equality at qpos = 0 taken as coinciding: a file assembled to its printed digits (17
#: significant, or the 6 of a hand-written file) passes, an unassembled one differs by far more.
ASSEMBLY_TOL_M = 1e-6

_HINGES = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_SLIDES = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class PinocchioLoopDynamics:
    """The rigid solution at one state (vectors in the file's joint order).

    Attributes:
        qdd: joint accelerations (n,) [rad/s² or m/s²].
        generalized_force: Jᵀλ (n,) [N m or N], the constraint forces in joint space.
        lam: Pinocchio's λ (m,), each constraint's force in its first frame (``LOCAL``), the
            min-norm one when J loses rank.
        rank: rank of the constraint Jacobian J (m, n).
        iterations: proximal iterations used.
    """

    qdd: np.ndarray
    generalized_force: np.ndarray
    lam: np.ndarray
    rank: int
    iterations: int


def _is_rotation(r: np.ndarray) -> bool:
    return (
        bool(np.all(np.isfinite(r)))
        and np.allclose(r.T @ r, np.eye(3), atol=1e-9)
        and (np.linalg.det(r) > 0)
    )


class PinocchioLoops:
    """An MJCF with loop closures, loaded by Pinocchio.

    Args:
        path: the MJCF file (the spec's subset: one root body, hinge and slide joints, connect
            and weld equalities; :func:`.loop_reading.read_loop_file` says what is refused).

    Raises:
        ModelFileError: the file is outside the subset (naming file, element, value).
        EngineError: Pinocchio loaded something else than the file says (a joint missing or of
            another type, a constraint it did not load).
    """

    def __init__(self, path):
        self.path = Path(path)
        self.file = read_loop_file(self.path)
        with tempfile.TemporaryDirectory() as tmp:
            source, self.notes = self._without_site_equalities(Path(tmp))
            model, points, frames = pin.buildModelAndConstraintsFromMJCF(str(source))
        model.gravity = pin.Motion(np.concatenate([self.file.gravity_m_s2, np.zeros(3)]))
        self.model = model
        self.data = model.createData()
        self._check_joints()
        n = len(self.file.joints)
        self.n = n
        #: Pinocchio's v index of each joint in file order.
        self._idx = np.array(
            [model.joints[model.getJointId(j.name)].idx_v for j in self.file.joints], dtype=int
        )
        rigid = [pin.convertToRigidConstraintModel(model, c) for c in points] + [
            pin.convertToRigidConstraintModel(model, c) for c in frames
        ]
        self.constraints = self._match_constraints(rigid)
        self.cdatas = [c.createData() for c in self.constraints]
        self.m = sum(3 if c.type == pin.ContactType.CONTACT_3D else 6 for c in self.constraints)
        pin.initConstraintDynamics(model, self.data, self.constraints, self.cdatas)
        self.settings = pin.ProximalSettings(PROX_ACCURACY, PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)

    # -- loading -------------------------------------------------------------------------------

    def _check_joints(self) -> None:
        model = self.model
        names = list(model.names)[1:]
        want = list(self.file.joint_names)
        if sorted(names) != sorted(want):
            raise EngineError(f"{self.path}: Pinocchio loaded joints {names}, the file has {want}")
        for joint in self.file.joints:
            jm = model.joints[model.getJointId(joint.name)]
            kind = "hinge" if jm.shortname() in _HINGES else (
                "slide" if jm.shortname() in _SLIDES else None
            )  # fmt: skip
            if kind != joint.kind or jm.nq != 1 or jm.nv != 1:
                raise EngineError(
                    f"{self.path}: joint '{joint.name}' is a {joint.kind} in the file, "
                    f"Pinocchio loaded {jm.shortname()}"
                )

    def _joint_id(self, body: str | None) -> int:
        joint = self.file.moving_joint(body)
        return 0 if joint is None else self.model.getJointId(joint)

    def _match_constraints(self, rigid):
        """Pinocchio's constraints in the file's order."""
        used = [False] * len(rigid)
        out = []
        for eq in self.file.equalities:
            ctype = (
                pin.ContactType.CONTACT_3D if eq.kind == "connect" else pin.ContactType.CONTACT_6D
            )
            j1, j2 = self._joint_id(eq.body1), self._joint_id(eq.body2)
            pick = next(
                (
                    i
                    for i, c in enumerate(rigid)
                    if not used[i] and c.type == ctype and (c.joint1_id, c.joint2_id) == (j1, j2)
                ),
                None,
            )
            if pick is None:
                raise EngineError(
                    f"{self.path}: Pinocchio loaded no {eq.kind} between joints {j1} and {j2} "
                    f"for equality {eq.index} '{eq.name}'"
                )
            used[pick] = True
            c = rigid[pick]
            for side in (1, 2):
                r = getattr(c, f"joint{side}_placement").rotation
                if not _is_rotation(r):
                    raise EngineError(
                        f"{self.path}: Pinocchio loaded equality {eq.index} '{eq.name}' with a "
                        f"joint{side} placement that is not a rotation: {r.tolist()}"
                    )
            out.append(c)
        if not all(used):
            raise EngineError(f"{self.path}: Pinocchio loaded constraints the file does not have")
        return out

    def _without_site_equalities(self, tmp: Path) -> tuple[Path, tuple[str, ...]]:
        """The file to give Pinocchio's parser: the file itself, or a copy in ``tmp`` with every
        site equality written with bodies (see the module's docstring), and a note for each."""
        root, _ = parse_xml_safely(self.path, kind="MJCF")
        notes = []
        elements = [
            el for block in root.findall("equality") for el in block if isinstance(el.tag, str)
        ]
        for eq, el in zip(self.file.equalities, elements, strict=True):
            if eq.site1 is None:
                continue
            f1 = self.file.site_world_pose(eq.site1)
            f2 = self.file.site_world_pose(eq.site2)
            rows = 3 if eq.kind == "connect" else 4
            if not np.allclose(
                f1[:rows, :4] if rows == 4 else f1[:3, 3],
                f2[:rows, :4] if rows == 4 else f2[:3, 3],
                atol=ASSEMBLY_TOL_M,
            ):
                raise ModelFileError(
                    self.path,
                    f"the sites of a {eq.kind} must coincide at qpos = 0 (the file assembled)",
                    element=f"<{eq.kind} site1='{eq.site1}' site2='{eq.site2}'>",
                    value=np.round(f2 - f1, 9).tolist(),
                )
            site = self.file.sites[eq.site1]
            for attr in ("site1", "site2"):
                del el.attrib[attr]
            el.set("body1", site.body)
            el.set("body2", self.file.sites[eq.site2].body)
            anchor = site.pos if eq.kind == "connect" else self.file.sites[eq.site2].pos
            el.set("anchor", " ".join(repr(float(x)) for x in anchor))
            notes.append(
                f"equality {eq.index} ({eq.kind} '{eq.name}', sites '{eq.site1}', '{eq.site2}') "
                f"given to Pinocchio as a {eq.kind} of bodies '{site.body}' and "
                f"'{self.file.sites[eq.site2].body}' (its MJCF parser misreads a site of the "
                f"world body, so no site equality is given to it)"
            )
        if not notes:
            return self.path, ()
        out = tmp / self.path.name
        out.write_bytes(etree.tostring(root))
        return out, tuple(notes)

    def _pin(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise ValueError(f"expected a vector of {self.n} joint values, got shape {x.shape}")
        out = np.zeros(self.model.nv)
        out[self._idx] = x
        return out

    def loaded(self) -> LoopsReading:
        """What Pinocchio loaded, at qpos = 0, in world coordinates (see :class:`LoopsReading`)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, np.zeros(model.nq))
        joints = []
        for fj in self.file.joints:
            j = model.getJointId(fj.name)
            jm = model.joints[j]
            jd = jm.createData()
            jm.calc(jd, np.zeros(1))
            s = np.asarray(jd.S).ravel()
            axis = s[3:] if fj.kind == "hinge" else s[:3]
            o = data.oMi[j]
            inertia = model.inertias[j]
            joints.append(
                JointReading(
                    fj.name,
                    fj.kind,
                    jm.shortname(),
                    o.rotation @ axis,
                    o.translation.copy(),
                    float(inertia.mass),
                    o.act(inertia.lever),
                    o.rotation @ inertia.inertia @ o.rotation.T,
                )
            )
        cons = []
        for eq, c in zip(self.file.equalities, self.constraints, strict=True):
            f1 = (data.oMi[c.joint1_id] * c.joint1_placement).homogeneous
            f2 = (data.oMi[c.joint2_id] * c.joint2_placement).homogeneous
            cons.append(
                ConstraintReading(
                    eq.index,
                    eq.kind,
                    eq.name,
                    self.file.moving_joint(eq.body1),
                    self.file.moving_joint(eq.body2),
                    f1[:3, 3].copy(),
                    f2[:3, 3].copy(),
                    f1,
                    f2,
                )
            )
        return LoopsReading(
            f"pinocchio {pin.__version__}",
            np.asarray(model.gravity.linear).copy(),
            tuple(joints),
            tuple(cons),
            self.notes,
        )

    # -- kinematics ----------------------------------------------------------------------------

    def _calc(self, qp: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, qp)
        for c, cd in zip(self.constraints, self.cdatas, strict=True):
            c.calc(self.model, self.data, cd)

    def constraint_residual(self, q) -> np.ndarray:
        """Pinocchio's positional error of each constraint, stacked (m,): −c1Mc2.translation
        [m] for a connect, −log6(c1Mc2) (linear [m], angular [rad]) for a weld, in each
        constraint's first frame. Zero on the constraint manifold; its derivative there is
        :meth:`constraint_jacobian`."""
        self._calc(self._pin(q))
        out = []
        for c, cd in zip(self.constraints, self.cdatas, strict=True):
            if c.type == pin.ContactType.CONTACT_3D:
                out.append(-cd.c1Mc2.translation)
            else:
                out.append(-pin.log6(cd.c1Mc2).vector)
        return np.concatenate(out) if out else np.zeros(0)

    def constraint_jacobian(self, q) -> np.ndarray:
        """Pinocchio's constraint Jacobian J (m, n), columns in file order."""
        qp = self._pin(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        self._calc(qp)
        j = pin.getConstraintsJacobian(self.model, self.data, self.constraints, self.cdatas)
        return np.asarray(j)[:, self._idx]

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) (n, n) from ``crba``, file order."""
        m = pin.crba(self.model, self.data, self._pin(q))
        return np.asarray(m)[np.ix_(self._idx, self._idx)]

    def nonlinear_effects(self, q, v) -> np.ndarray:
        """h(q, v) (n,) = Coriolis, centrifugal and gravity (``nonLinearEffects``), file order."""
        return np.asarray(pin.nonLinearEffects(self.model, self.data, self._pin(q), self._pin(v)))[
            self._idx
        ]

    # -- dynamics ------------------------------------------------------------------------------

    def dynamics(self, q, v, tau) -> PinocchioLoopDynamics:
        """The rigid solution: M q̈ + h = τ + Jᵀλ with J q̈ = −J̇v (``pin.constraintDynamics``).

        Args:
            q, v, tau: joint positions, velocities and efforts (n,) in file order; (q, v) should
                be consistent (residual 0, J v = 0), else the acceleration-level constraint
                holds for the state given.

        Raises:
            EngineError: the result is not finite.
        """
        qp, vp, tp = self._pin(q), self._pin(v), self._pin(tau)
        if not self.constraints:  # a tree (a benchmark without loops): the free dynamics
            a = np.asarray(pin.aba(self.model, self.data, qp, vp, tp)).copy()
            zero = np.zeros(self.model.nv)
            return PinocchioLoopDynamics(a[self._idx], zero[self._idx], np.zeros(0), 0, 0)
        a = pin.constraintDynamics(
            self.model, self.data, qp, vp, tp, self.constraints, self.cdatas, self.settings
        )
        a = np.asarray(a).copy()
        lam = np.asarray(self.data.lambda_c).copy()
        iterations = int(self.settings.iter)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(lam))):
            raise EngineError(
                "pinocchio",
                f"constraintDynamics gave no finite solution in {iterations} iterations",
                path=self.path,
            )
        jac = np.asarray(
            pin.getConstraintsJacobian(self.model, self.data, self.constraints, self.cdatas)
        )
        force = jac.T @ lam
        return PinocchioLoopDynamics(
            a[self._idx], force[self._idx], lam, int(np.linalg.matrix_rank(jac)), iterations
        )

    # -- sites and springs ---------------------------------------------------------------------

    def _site_frame(self, site: str) -> int | None:
        if site not in self.file.sites:
            raise KeyError(f"no site '{site}' in {self.path}")
        if self.file.moving_joint(self.file.sites[site].body) is None:
            return None
        fid = self.model.getFrameId(site, pin.FrameType.OP_FRAME)
        if fid >= self.model.nframes:
            raise EngineError(f"{self.path}: Pinocchio made no frame of site '{site}'")
        return fid

    def site_position(self, q, site: str) -> np.ndarray:
        """World position (3,) [m] of a site (Pinocchio's frame; a site on the world body, which
        Pinocchio does not load, from the file)."""
        fid = self._site_frame(site)
        if fid is None:
            return self.file.site_world_pose(site)[:3, 3].copy()
        pin.framesForwardKinematics(self.model, self.data, self._pin(q))
        return self.data.oMf[fid].translation.copy()

    def site_jacobian(self, q, site: str) -> np.ndarray:
        """Jacobian (3, n) of a site's world position (``LOCAL_WORLD_ALIGNED``), file order."""
        fid = self._site_frame(site)
        if fid is None:
            return np.zeros((3, self.n))
        jac = pin.computeFrameJacobian(
            self.model, self.data, self._pin(q), fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.asarray(jac)[:3, self._idx]

    def spring_torque(self, q, v, site1: str, site2: str, k, L0, c=0.0) -> np.ndarray:
        """Joint efforts (n,) of a linear spring-damper between two sites (a spatial tendon with
        one ``springlength``), from Pinocchio's kinematics: tension T = k (L − L0) + c L̇ along
        the line, τ = −T (J2 − J1)ᵀ u with u the unit vector from site1 to site2.

        Args:
            k: stiffness [N/m]; L0: rest length [m]; c: damping [N s/m].
        """
        p1, p2 = self.site_position(q, site1), self.site_position(q, site2)
        j1, j2 = self.site_jacobian(q, site1), self.site_jacobian(q, site2)
        d = p2 - p1
        length = float(np.linalg.norm(d))
        u = d / length
        moment = (j2 - j1).T @ u
        tension = k * (length - L0) + c * float(moment @ np.asarray(v, dtype=float))
        return -tension * moment
