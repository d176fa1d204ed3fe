"""Probes of the installed engine's behaviour, measured rather than assumed from its version.

MuJoCo 4.1.0 changed what a spatial tendon with ``springlength="0 L"`` does (a *cable*: a
smooth pull-only tension; before, a dead-band spring with a damper that always acted). The
harness compares like with like: :func:`probe_wire_law` puts a tendon with the wire's own
stiffness, damping and spring length on a one-dof test rig, sets it slack and taut, moving in
and out, reads the force MuJoCo applies, and names the law of :mod:`bgcrane.laws.wire` it follows.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from bgcrane.errors import EngineError, ModelFileError
from bgcrane.laws.wire import WIRE_LAWS, tension

from .mujoco_backend import load_model, mjcf_path

__all__ = [
    "WireLawProbe",
    "engine_wire_law",
    "probe_free_joint",
    "probe_wire_law",
]

#: Laws in the order a probe that cannot tell them apart (an undamped wire) reports them.
_PREFERENCE = ("smooth_cable", "slack_damped", "physical")
#: A law matches the engine when every probed tension agrees with it to this fraction of the
#: state's force scale max(S, |D|): both sides evaluate a few flops on the same doubles
#: (round-off ~1e-16), while the laws differ by O(1) of the scale in at least one state.
MATCH_RTOL = 1e-9


@dataclass(frozen=True)
class WireLawProbe:
    """What the probe measured.

    Attributes:
        law: the law of :data:`bgcrane.laws.wire.WIRE_LAWS` the engine applied (the first of
            ``matches`` in the order smooth_cable, slack_damped, physical).
        matches: every law that reproduced all probed tensions (all three for an undamped
            wire, on which they coincide).
        engine: ``'mujoco'``. version: its ``__version__``.
        stiffness_n_m, damping_n_s_m: the tendon's k [N/m] and c [N s/m].
        springlength_m: the tendon's ``springlength`` (lower, upper) [m].
        states: one dict per probed state: ``state`` (words), ``stretch_m`` (l − L),
            ``rate_m_s`` (l̇), ``spring_n`` (S), ``damper_n`` (D), ``tension_n`` (measured T,
            positive pulls) and ``predicted_n`` (T of each law).
    """

    law: str
    matches: tuple[str, ...]
    engine: str
    version: str
    stiffness_n_m: float
    damping_n_s_m: float
    springlength_m: tuple[float, float]
    states: list[dict] = field(default_factory=list)

    def as_dict(self) -> dict:
        """JSON-ready (``results.json``)."""
        return {
            "law": self.law,
            "matches": list(self.matches),
            "engine": self.engine,
            "version": self.version,
            "stiffness_n_m": self.stiffness_n_m,
            "damping_n_s_m": self.damping_n_s_m,
            "springlength_m": list(self.springlength_m),
            "states": self.states,
        }

    def summary(self) -> str:
        """One sentence for the report."""
        taut = next(s for s in self.states if s["state"] == "taut, lengthening fast")
        return (
            f"MuJoCo {self.version} applies the '{self.law}' wire law (probe: a tendon with the "
            f"wire's k, c and springlength {self.springlength_m[0]:g} {self.springlength_m[1]:g}"
            f"; taut and lengthening with S = {taut['spring_n']:.4g} N, D = "
            f"{taut['damper_n']:.4g} N it pulls with {taut['tension_n']:.6g} N, where S + D = "
            f"{taut['spring_n'] + taut['damper_n']:.6g} N; slack and moving it pulls with "
            f"{self.states[0]['tension_n']:.4g} N)."
        )


def _rig_xml(stiffness: float, damping: float, lower: float, upper: float) -> str:
    """A tendon from a world site to a 1 kg slider moving along it (l = upper + qpos, so
    dl/dqpos = 1 and MuJoCo's generalized passive force is −T)."""
    return f"""<mujoco model="wire_law_probe">
  <option gravity="0 0 0"/>
  <worldbody>
    <site name="top" pos="0 0 0"/>
    <body name="load" pos="0 0 {-upper!r}">
      <joint name="slide" type="slide" axis="0 0 -1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <site name="hook" pos="0 0 0"/>
    </body>
  </worldbody>
  <tendon>
    <spatial name="wire" stiffness="{stiffness!r}" damping="{damping!r}"
             springlength="{lower!r} {upper!r}">
      <site site="top"/>
      <site site="hook"/>
    </spatial>
  </tendon>
</mujoco>
"""


def probe_wire_law(
    stiffness_n_m: float = 1.0e4,
    damping_n_s_m: float = 1.0e3,
    springlength_m: tuple[float, float] = (0.0, 1.0),
) -> WireLawProbe:
    """Measure which wire law the installed MuJoCo applies to a spatial tendon.

    The rig holds the tendon slack (5 % short) moving in and out, and taut (stretch 1e-3 of
    L) lengthening fast (D = 2 S), lengthening slowly (D = S / 10), shortening (D = −S / 2)
    and shortening fast (D = −3 S). The laws differ there: slack and moving, only
    ``slack_damped`` has a force (±S); taut, ``smooth_cable`` differs from S + D by O(S)
    when |D| ~ S, and ``physical`` is zero where S + D < 0.

    Args:
        stiffness_n_m: k [N/m], > 0.
        damping_n_s_m: c [N s/m], ≥ 0.
        springlength_m: (lower, upper) [m], as MJCF ``springlength``; upper > 0.

    Returns:
        The probe's measurements and the law.

    Raises:
        EngineError: MuJoCo applies none of the known laws (the message gives the numbers).
    """

    k, c = float(stiffness_n_m), float(damping_n_s_m)
    lower, upper = (float(x) for x in springlength_m)
    model = mujoco.MjModel.from_xml_string(_rig_xml(k, c, lower, upper))
    data = mujoco.MjData(model)
    x_taut = 1e-3 * upper
    s_taut = k * x_taut
    # Rates that make D a given multiple of S; an undamped wire gets a plain 0.1 m/s.
    unit = s_taut / c if c > 0.0 else 0.1
    states = [
        ("slack, shortening", -0.05 * upper, -unit),
        ("slack, lengthening", -0.05 * upper, unit),
        ("taut, lengthening fast", x_taut, 2.0 * unit),
        ("taut, lengthening slowly", x_taut, 0.1 * unit),
        ("taut, shortening", x_taut, -0.5 * unit),
        ("taut, shortening fast", x_taut, -3.0 * unit),
    ]
    rows, mismatch = [], {law: 0.0 for law in WIRE_LAWS}
    for label, x, rate in states:
        data.qpos[0], data.qvel[0] = x, rate
        mujoco.mj_forward(model, data)
        measured = 0.0 - float(data.qfrc_passive[0])  # 0 - x: no '-0.0'
        stretch = max(0.0, float(data.ten_length[0]) - upper)
        spring, damper = k * stretch, c * rate
        scale = max(spring, abs(damper), 1e-300)
        predicted = {law: float(tension(stretch, rate, k, c, law)) for law in WIRE_LAWS}
        for law, value in predicted.items():
            mismatch[law] = max(mismatch[law], abs(measured - value) / scale)
        rows.append(
            {
                "state": label,
                "stretch_m": float(data.ten_length[0]) - upper,
                "rate_m_s": rate,
                "spring_n": spring,
                "damper_n": damper,
                "tension_n": measured,
                "predicted_n": predicted,
            }
        )
    matches = tuple(law for law in _PREFERENCE if mismatch[law] <= MATCH_RTOL)
    if not matches:
        table = "; ".join(
            f"{r['state']}: T = {r['tension_n']:.6g} N (S = {r['spring_n']:.4g}, "
            f"D = {r['damper_n']:.4g})"
            for r in rows
        )
        raise EngineError(
            "mujoco",
            f"MuJoCo {mujoco.__version__} applies a tendon law bgcrane does not know "
            f"(springlength {lower:g} {upper:g}): {table}",
        )
    return WireLawProbe(
        law=matches[0],
        matches=matches,
        engine="mujoco",
        version=str(mujoco.__version__),
        stiffness_n_m=k,
        damping_n_s_m=c,
        springlength_m=(lower, upper),
        states=rows,
    )


@functools.cache
def engine_wire_law(mjcf: str = "crane", tendon: str = "wire") -> WireLawProbe:
    """The law the installed MuJoCo applies to a model's wire, probed with that tendon's own
    stiffness, damping and spring length (cached per process).

    Args:
        mjcf: a shipped model name or an MJCF path.
        tendon: the wire tendon's name.

    Raises:
        ModelFileError: the model has no such tendon.
        EngineError: see :func:`probe_wire_law`.
    """

    model = load_model(mjcf)
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, tendon)
    if i < 0:
        raise ModelFileError(mjcf_path(mjcf), "no wire tendon", element=f"tendon '{tendon}'")
    lower, upper = (float(x) for x in model.tendon_lengthspring[i])
    return probe_wire_law(
        float(model.tendon_stiffness[i]), float(model.tendon_damping[i]), (lower, upper)
    )


_FREE_BODY_XML = """<mujoco>
  <option gravity="0 0 0"/>
  <worldbody>
    <body name="b" pos="0.3 -0.2 0.5">
      <freejoint name="root"/>
      <inertial pos="0.1 0.2 -0.05" mass="2" diaginertia="0.1 0.2 0.3"/>
    </body>
  </worldbody>
</mujoco>"""


@functools.cache
def probe_free_joint() -> dict:
    """How the installed MuJoCo's free joint is parametrized, measured on a one-body model.

    Sets qpos to a 90° turn about z written (w, x, y, z) and reads the body's rotation; sets
    each velocity component alone and reads the body frame's velocity (``mj_objectVelocity``
    of the body frame, mjOBJ_XBODY, world axes) to tell whether it is in world or body axes.

    Returns:
        dict: ``quaternion`` (``'wxyz'`` or ``'xyzw'``), ``linear`` and ``angular``
        (``'world'`` or ``'local'``: the axes of qvel[0:3] and qvel[3:6]), ``point``
        (``'body origin'``: qvel[0:3] is the velocity of the body frame's origin, not of the
        COM), ``mujoco`` (version).

    Raises:
        EngineError: the engine does neither (then nothing here can compare with it).
    """

    m = mujoco.MjModel.from_xml_string(_FREE_BODY_XML)
    d = mujoco.MjData(m)
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    d.qpos[3:7] = (c, 0.0, 0.0, s)  # (w, x, y, z) of +90° about z
    mujoco.mj_kinematics(m, d)
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    rot = d.xmat[1].reshape(3, 3)
    if np.allclose(rot, rz, atol=1e-12):
        order = "wxyz"
    else:
        d.qpos[3:7] = (0.0, 0.0, s, c)
        mujoco.mj_kinematics(m, d)
        if not np.allclose(d.xmat[1].reshape(3, 3), rz, atol=1e-12):
            raise EngineError(
                "mujoco", "free joint: the quaternion is neither (w,x,y,z) nor (x,y,z,w)"
            )
        order = "xyzw"
    frames = {}
    res = np.zeros(6)
    for part, index in (("linear", 0), ("angular", 3)):
        d.qvel[:] = 0.0
        d.qvel[index] = 1.0  # along x of the axes the joint uses
        mujoco.mj_forward(m, d)
        mujoco.mj_objectVelocity(
            m, d, mujoco.mjtObj.mjOBJ_XBODY, 1, res, 0
        )  # body frame, world axes
        got = res[3:] if part == "linear" else res[:3]
        if part == "angular":
            # Turning alone: the point whose velocity qvel[0:3] is stays still.
            point = "body origin" if np.allclose(res[3:], 0.0, atol=1e-12) else "another point"
        if np.allclose(got, rot[:, 0], atol=1e-12):
            frames[part] = "local"
        elif np.allclose(got, (1.0, 0.0, 0.0), atol=1e-12):
            frames[part] = "world"
        else:
            raise EngineError(
                "mujoco", f"free joint: {part} velocity in neither world nor body axes: {got}"
            )
    return {
        "quaternion": order,
        "linear": frames["linear"],
        "angular": frames["angular"],
        "point": point,
        "mujoco": mujoco.__version__,
    }
