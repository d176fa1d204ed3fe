"""What a 3-D view needs from a compiled MJCF: its geoms, spatial tendons and body poses."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["GeomShape", "SceneModel", "TendonPath", "body_poses", "scene_model"]

#: MuJoCo's geom types a view draws, by the name the viewer script knows them by.
GEOM_TYPES = ("plane", "hfield", "sphere", "capsule", "ellipsoid", "cylinder", "box", "mesh")


@dataclass(frozen=True)
class GeomShape:
    """One geom in its body's frame.

    Attributes:
        body: index of the body it is fixed to (MuJoCo's, 0 = world).
        kind: one of :data:`GEOM_TYPES`.
        size: MuJoCo's geom_size [m], shape (3,) (half-sizes, radius, half-length).
        pos: position in the body frame [m], shape (3,).
        quat: orientation in the body frame, (w, x, y, z).
        rgba: colour, shape (4,).
        vertices: a mesh's vertices in the geom frame [m], shape (V, 3), else None.
        faces: a mesh's triangles, shape (F, 3), else None.
    """

    body: int
    kind: str
    size: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    rgba: np.ndarray
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None


@dataclass(frozen=True)
class TendonPath:
    """A spatial tendon drawn as a polyline through its sites.

    Attributes:
        name: the tendon's name.
        points: ``(body index, position in that body's frame [m])`` per site, in order.
        width: the tendon's drawing width [m].
    """

    name: str
    points: tuple[tuple[int, np.ndarray], ...]
    width: float


@dataclass(frozen=True)
class SceneModel:
    """The drawable parts of a compiled model."""

    body_names: tuple[str, ...]
    geoms: tuple[GeomShape, ...]
    tendons: tuple[TendonPath, ...]


def scene_model(model) -> SceneModel:
    """The geoms and spatial tendons of a ``mujoco.MjModel``, in body frames."""

    names = tuple(
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        for b in range(model.nbody)
    )
    geoms = []
    for g in range(model.ngeom):
        kind = GEOM_TYPES[int(model.geom_type[g])]
        verts = faces = None
        if kind == "mesh":
            d = int(model.geom_dataid[g])
            va, vn = int(model.mesh_vertadr[d]), int(model.mesh_vertnum[d])
            fa, fn = int(model.mesh_faceadr[d]), int(model.mesh_facenum[d])
            verts = np.array(model.mesh_vert[va : va + vn], dtype=float)
            faces = np.array(model.mesh_face[fa : fa + fn], dtype=int)
        geoms.append(
            GeomShape(
                body=int(model.geom_bodyid[g]),
                kind=kind,
                size=np.array(model.geom_size[g], dtype=float),
                pos=np.array(model.geom_pos[g], dtype=float),
                quat=np.array(model.geom_quat[g], dtype=float),
                rgba=np.array(model.geom_rgba[g], dtype=float),
                vertices=verts,
                faces=faces,
            )
        )
    tendons = []
    for t in range(model.ntendon):
        adr, num = int(model.tendon_adr[t]), int(model.tendon_num[t])
        pts = []
        for w in range(adr, adr + num):
            if int(model.wrap_type[w]) != mujoco.mjtWrap.mjWRAP_SITE:
                continue  # a wrapping geom or pulley: the polyline goes through the sites only
            s = int(model.wrap_objid[w])
            pts.append((int(model.site_bodyid[s]), np.array(model.site_pos[s], dtype=float)))
        if len(pts) >= 2:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, t) or f"tendon{t}"
            tendons.append(TendonPath(name, tuple(pts), float(model.tendon_width[t])))
    return SceneModel(names, tuple(geoms), tuple(tendons))


def body_poses(model, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World poses of every body along a trajectory (MuJoCo's forward kinematics).

    Args:
        model: ``mujoco.MjModel``.
        qpos: generalized positions, shape (T, nq).

    Returns:
        positions [m], shape (T, nbody, 3), and orientations (w, x, y, z), shape (T, nbody, 4).
    """

    qpos = np.asarray(qpos, dtype=float)
    if qpos.ndim != 2 or qpos.shape[1] != model.nq:
        raise ValueError(f"qpos must have shape (T, {model.nq}), got {qpos.shape}")
    data = mujoco.MjData(model)
    pos = np.zeros((len(qpos), model.nbody, 3))
    quat = np.zeros((len(qpos), model.nbody, 4))
    for k, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pos[k] = data.xpos
        quat[k] = data.xquat
    return pos, quat
