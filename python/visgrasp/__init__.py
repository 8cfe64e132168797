"""visgrasp: grasp an object it has never seen, from a few calibrated views.

The pipeline of the C++ library (``pipeline::Run``: silhouettes, preshape, the elastic surface
shrinking onto the visual hull and the grasp planner in parallel, the finger trajectories), with
numpy in and out. Options are keywords with the command line's names (``visgrasp run --help``):
``kn=0.5`` is ``--kn 0.5``, ``physics=True`` is ``--physics``. docs/python.md.

    import visgrasp
    scene = visgrasp.render_object("teddy")          # or visgrasp.load_views("my_views/")
    result = visgrasp.run(scene, hand="radial3", fingers=3)
    result.grasp.contacts                             # (3, 3) world, m
    result.trajectory.q                               # (T, dof) joint positions
"""

from dataclasses import dataclass, field
import json as _json

import numpy as _np

from . import _visgrasp

__all__ = ["Hand", "Result", "Scene", "View", "ViewSet", "load_views", "render_object", "run",
           "simulate"]

Scene = _visgrasp.Scene


def _args(options):
    """Keywords as the command line's arguments: name_with_underscores=value -> --name-with-..."""
    args = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            args += [flag] + [str(v) for v in value]
        else:
            args += [flag, str(value)]
    return args


def load_views(path, **options):
    """The views of a folder with views.yaml, or of a Middlebury folder (real images)."""
    return _visgrasp.load_scene(["--views", str(path)] + _args(options))


def render_object(name_or_mesh, size=None, views=13, **options):
    """A simulated scene as ``visgrasp render`` makes it: a procedural object (teddy, bottle,
    box, ..., gen:N) or a mesh file, photographed by ``views`` cameras; its true object is known
    (evaluation). Further keywords as the CLI's (seed, distance, background, noise, ...)."""
    return _visgrasp.load_scene(
        ["--object", str(name_or_mesh), "--num-views", str(views)]
        + (["--size", str(size)] if size is not None else [])
        + _args(options))


@dataclass
class View:
    """One calibrated view from numpy: ``image`` (H, W, 3) or ``mask`` (H, W) uint8 (255 object),
    ``K`` 3x3 intrinsics in pixels, ``T_world_cam`` 4x4 camera-to-world pose, ``dist`` OpenCV's
    k1, k2, p1, p2, k3 (None: no distortion)."""
    K: object
    T_world_cam: object
    image: object = None
    mask: object = None
    dist: object = None
    name: str = None

    def _dict(self):
        return {"image": self.image, "mask": self.mask, "K": self.K,
                "T_world_cam": self.T_world_cam, "dist": self.dist, "name": self.name}


def ViewSet(views, support_plane=None):
    """A scene from a list of View; ``support_plane`` (a, b, c, d): the object stands on the
    side a x + b y + c z + d >= 0 (the table). Bad arrays raise ValueError naming the view."""
    return _visgrasp.make_scene([v._dict() if isinstance(v, View) else dict(v) for v in views],
                                support_plane)


class Hand:
    """A hand from a shipped name (radial3, radial4) or a URDF file."""

    def __init__(self, name_or_urdf):
        self._hand = _visgrasp.Hand(str(name_or_urdf))
        self.name_or_urdf = str(name_or_urdf)

    name = property(lambda self: self._hand.name)
    fingers = property(lambda self: self._hand.fingers, doc="the fingers' tip link names")
    joint_names = property(lambda self: self._hand.joint_names,
                           doc="per finger, its independent joints")
    tip_radii = property(lambda self: self._hand.tip_radii, doc="per finger, m")
    mid_range = property(lambda self: self._hand.mid_range,
                         doc="per finger, its independent joints at the middle of their limits")

    def fk(self, finger, q):
        """The fingertip (palm frame, m) of ``finger`` at its independent joints ``q``."""
        return _np.asarray(self._hand.fk(int(finger), _np.asarray(q, dtype=float)))

    def ik(self, finger, target, q0=None):
        """Position IK to a palm-frame target: dict(q, residual_m, status, iterations)."""
        return self._hand.ik(int(finger), _np.asarray(target, dtype=float),
                             None if q0 is None else _np.asarray(q0, dtype=float))

    def __reduce__(self):
        return (Hand, (self.name_or_urdf,))


@dataclass
class Grasp:
    contacts: _np.ndarray = None    # (n, 3) world, m
    normals: _np.ndarray = None     # (n, 3) outward
    wrist: _np.ndarray = None       # 4x4 palm pose in the world
    fingers: list = field(default_factory=list)  # the hand's finger per contact


@dataclass
class Trajectory:
    t: _np.ndarray = None           # (T,) s
    q: _np.ndarray = None           # (T, dof) joint positions
    joint_names: list = field(default_factory=list)


class Result:
    """A run's outcome: ``status`` ("ok" or why not), ``ok``, ``message``, ``grasp``,
    ``trajectory``, ``to_dict()`` (result.json's content) and ``write(dir)`` (the run folder).
    Picklable; an unpickled result keeps everything but its meshes and images, so only a result
    that has not been through pickle can ``write``."""

    def __init__(self, native):
        self._native = native
        self.status = native.status
        self.message = native.message
        self.exit_code = native.exit_code
        a = native.arrays()
        self.grasp = Grasp(a.get("contacts"), a.get("normals"), a.get("wrist"),
                           list(a.get("fingers", [])))
        self.trajectory = Trajectory(a.get("t"), a.get("q"), list(a.get("joint_names", [])))
        self._json = native.to_json()

    @property
    def ok(self):
        return self.exit_code == 0

    def to_dict(self):
        return _json.loads(self._json)

    def write(self, directory):
        if self._native is None:
            raise RuntimeError("this result came through pickle and no longer has its meshes and "
                               "images: write the run folder before pickling it")
        self._native.write(str(directory))

    def dexgraspnet(self, hand, object_pose=None, scale=1.0):
        """The grasp in DexGraspNet's layout (docs/python.md): ``{"scale": scale, "qpos": {...}}``
        with the palm's pose as ``WRJTx``, ``WRJTy``, ``WRJTz`` (m) and ``WRJRx``, ``WRJRy``,
        ``WRJRz`` (static-frame x-y-z Euler angles, rad: R = Rz Ry Rx, transforms3d's "sxyz"), in
        ``object_pose``'s frame (a 4x4 world pose of the object; default the world), and every
        independent joint of ``hand`` (the Hand the run planned with) by its URDF name: each used
        finger at its contact (``closing.q_contact``, else its floating point), the others at
        mid-range. Raises ValueError when the run has no hand check."""
        g = self.to_dict().get("grasp", {})
        h = g.get("hand")
        if not h or "wrist_pose" not in g:
            raise ValueError("this run has no hand check (plan or run with a hand): no qpos")
        if h.get("name") != hand.name:
            raise ValueError(f"the run was planned with {h.get('name')}, not {hand.name}")
        w = g["wrist_pose"]
        x, y, z, qw = w["rotation_xyzw"]
        R = _np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * qw), 2 * (x * z + y * qw)],
                       [2 * (x * y + z * qw), 1 - 2 * (x * x + z * z), 2 * (y * z - x * qw)],
                       [2 * (x * z - y * qw), 2 * (y * z + x * qw), 1 - 2 * (x * x + y * y)]])
        T = _np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = w["translation"]
        if object_pose is not None:
            T = _np.linalg.solve(_np.asarray(object_pose, dtype=float), T)
        R = T[:3, :3]
        qpos = {"WRJTx": float(T[0, 3]), "WRJTy": float(T[1, 3]), "WRJTz": float(T[2, 3]),
                "WRJRx": float(_np.arctan2(R[2, 1], R[2, 2])),
                "WRJRy": float(_np.arcsin(_np.clip(-R[2, 0], -1.0, 1.0))),
                "WRJRz": float(_np.arctan2(R[1, 0], R[0, 0]))}
        q = [list(m) for m in hand.mid_range]
        for f in h["fingers"]:
            closing = f.get("closing") or {}
            q[f["finger"]] = list(closing.get("q_contact") or f["joint_positions"])
        for names, values in zip(hand.joint_names, q):
            for n, v in zip(names, values):
                qpos[n] = float(v)
        return {"scale": float(scale), "qpos": qpos}

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_native"] = None
        return state

    def __repr__(self):
        return f"visgrasp.Result(status={self.status!r}, message={self.message!r})"


def run(scene, hand="radial3", fingers=3, **options):
    """The pipeline on ``scene`` (load_views, render_object or ViewSet) with ``hand`` (a Hand, a
    shipped name or a URDF) and ``fingers`` contacts; keywords as ``visgrasp run``'s options
    (``kn=0.5``, ``physics=True``, ``no_figures=True``, ...). A bad option raises ValueError
    with the CLI's message. The GIL is released while the pipeline runs."""
    native_hand = hand._hand if isinstance(hand, Hand) else None
    name = hand.name_or_urdf if isinstance(hand, Hand) else str(hand)
    args = ["--hand", name, "--fingers", str(int(fingers))] + _args(options)
    return Result(_visgrasp.run(scene, native_hand, args))


def simulate(result, hand=None, **options):
    """The grasp of a finished run in MuJoCo, as ``visgrasp simulate`` and ``run --physics`` do
    (docs/physics.md): on the true object where the run knows it, else on the reconstruction.
    Keywords as the CLI's physics options (``hand_model="full"``, ``object_mass=0.2``,
    ``physics_mu=0.8``, ``squeeze=5``, ``shake=True``, ...). Returns physics.json's content as a
    dict (``success``, ``verdict``, ``reason``, ``directions``, ...). ``hand``: the run's hand
    by default (a Hand is faster: not loaded again)."""
    if result._native is None:
        raise RuntimeError("this result came through pickle and no longer has its meshes: "
                           "simulate it before pickling it")
    native_hand = hand._hand if isinstance(hand, Hand) else (
        None if hand is None else Hand(hand)._hand)
    return _json.loads(_visgrasp.simulate(result._native, native_hand, _args(options)))

