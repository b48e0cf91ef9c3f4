"""The MJCF builder of the tabletop scenes: one parametrised generator, :func:`build_scene_xml`,
driven by a :class:`SceneSpec`.

Every scene has

- a table whose top is the plane ``z = 0`` and whose workspace is centred on the origin (App. D);
- a hand: a free body without gravity, welded to a mocap target that the action moves (a position
  controller, as the Sawyer's end-effector control in App. D), so contacts can stop it;
- a visible two-link arm following the hand (kinematic capsules computed by inverse kinematics,
  no collisions) so that the frames contain the occlusions of a real arm;
- one object: a puck (pusher), a hinged door with a hook handle (door) or a cube with an
  intangible sphere around it (pickup, App. D);
- a camera ``"main"`` framing the workspace for 48 x 48 images, no shadows, low tessellation.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

#: Folder of the default XML of each scene (see :func:`sb3_skewfit.envs.tabletop.write_scene_assets`).
ASSET_DIR = Path(__file__).resolve().parent / "assets"

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class SceneCompileError(ValueError):
    """MuJoCo could not compile a scene (the message names the scene or file and MuJoCo's error)."""


@dataclass(frozen=True)
class SceneSpec:
    """Geometry of one tabletop scene (metres, radians; the table top is ``z = 0``).

    Only the fields of the chosen ``task`` are used for its object.

    :param name: scene name (``pusher``, ``door``, ``pickup`` for the defaults; the XML file name)
    :param task: which object to build: ``"pusher"``, ``"door"`` or ``"pickup"``
    :param hand_low: lower corner of the box the hand is commanded in (App. D state boxes)
    :param hand_high: upper corner of that box
    :param hand_start: hand position of the initial state
    :param camera: the ``"main"`` camera as a free camera: ``lookat``, ``distance``, ``azimuth``,
        ``elevation`` (degrees, MuJoCo's convention), plus optional ``fovy``
    :param table_half_size: half extent of the table top in x and y
    :param hand_radius: radius of the hand's contact geom (pusher fingertip, door knob)
    :param arm_base: shoulder position of the visible arm
    :param arm_lengths: upper-arm and forearm lengths (the arm must reach every hand position)
    :param wrist_length: length of the vertical wrist between the hand and the forearm
    :param arm_bend: direction the elbow bends towards (``(0, 0, 1)``: elbow up; a horizontal
        direction with ``arm_base`` at wrist height gives a SCARA-like arm that stays low)
    :param timestep: physics time step (the env step is ``frame_skip`` of these)
    :param puck_radius: pusher: puck radius (large enough to cover dozens of pixels at 48 px)
    :param puck_half_height: pusher: half the puck height
    :param puck_low: pusher: lower corner of the box the puck can slide in (App. D, 30 x 20 cm)
    :param puck_high: pusher: upper corner of that box
    :param puck_start: pusher: initial puck position
    :param puck_damping: pusher: sliding damping, so the puck stops soon after the hand leaves it
    :param door_hinge: door: (x, y) of the vertical hinge axis
    :param door_size: door: panel width, thickness and height
    :param door_max_angle: door: opening limit (App. D: 0.83 rad)
    :param door_damping: door: hinge damping (the door does not swing on after a pull)
    :param handle_span: door: distances from the hinge of the two handle stems
    :param handle_depth: door: how far the handle bar stands off the panel (the hook gap)
    :param handle_height: door: height of the handle bar
    :param cube_half_size: pickup: half edge of the cube
    :param sphere_radius: pickup: radius of the intangible sphere drawn around the cube (App. D)
    :param object_x: pickup: the fixed x of the object and the hand (App. D)
    :param object_start: pickup: initial (y, z) of the object
    :param colors: RGBA per part: ``table``, ``wall``, ``hand``, ``arm``, ``object``, ``handle``,
        ``backdrop``
    """

    name: str
    task: str
    hand_low: Vec3
    hand_high: Vec3
    hand_start: Vec3
    camera: dict[str, Any]
    table_half_size: Vec2 = (0.25, 0.2)
    hand_radius: float = 0.025
    arm_base: Vec3 = (0.0, 0.4, 0.22)
    arm_lengths: Vec2 = (0.32, 0.32)
    wrist_length: float = 0.12
    arm_bend: Vec3 = (0.0, 0.0, 1.0)
    timestep: float = 0.005
    puck_radius: float = 0.045
    puck_half_height: float = 0.015
    puck_low: Vec2 = (-0.15, -0.10)
    puck_high: Vec2 = (0.15, 0.10)
    puck_start: Vec2 = (0.0, 0.0)
    puck_damping: float = 2.0
    door_hinge: Vec2 = (0.12, 0.12)
    door_size: Vec3 = (0.22, 0.02, 0.25)
    door_max_angle: float = 0.83
    door_damping: float = 0.5
    handle_span: Vec2 = (0.06, 0.2)
    handle_depth: float = 0.07
    handle_height: float = 0.10
    cube_half_size: float = 0.02
    sphere_radius: float = 0.035
    object_x: float = 0.0
    object_start: Vec2 = (0.0, 0.02)
    colors: dict[str, tuple[float, float, float, float]] = field(
        default_factory=lambda: {
            "table": (0.62, 0.62, 0.58, 1.0),
            "wall": (0.35, 0.35, 0.38, 1.0),
            "hand": (0.15, 0.35, 0.95, 1.0),
            "arm": (0.22, 0.22, 0.26, 1.0),
            "object": (0.9, 0.15, 0.1, 1.0),
            "handle": (0.95, 0.75, 0.1, 1.0),
            "backdrop": (0.82, 0.86, 0.9, 1.0),
        }
    )

    def replace(self, **changes: Any) -> SceneSpec:
        """:return: a copy with some fields changed"""
        return dataclasses.replace(self, **changes)


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _camera_frame(camera: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, right and up axes of MuJoCo's free camera for ``camera`` (so a named camera and the
    same free-camera dict give the same image)."""
    az, el = math.radians(camera["azimuth"]), math.radians(camera["elevation"])
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.array([math.sin(az), -math.cos(az), 0.0])
    up = np.array([-math.sin(el) * math.cos(az), -math.sin(el) * math.sin(az), math.cos(el)])
    pos = np.asarray(camera["lookat"], dtype=float) - float(camera["distance"]) * forward
    return pos, right, up


def arm_elbow(
    shoulder: Sequence[float], wrist: Sequence[float], lengths: Sequence[float], bend: Sequence[float] = (0.0, 0.0, 1.0)
) -> tuple[float, float, float]:
    """Elbow position of a two-link arm reaching from ``shoulder`` to ``wrist``, bent towards
    ``bend`` in the plane through both (analytic inverse kinematics; plain floats, called every step).

    :param shoulder: shoulder position
    :param wrist: wrist position
    :param lengths: upper-arm and forearm lengths
    :param bend: direction the elbow bends towards
    :return: the elbow position
    """
    l1, l2 = lengths
    dx, dy, dz = wrist[0] - shoulder[0], wrist[1] - shoulder[1], wrist[2] - shoulder[2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = (dx / d, dy / d, dz / d) if d > 1e-9 else (0.0, 0.0, -1.0)
    d = min(max(d, abs(l1 - l2) + 1e-6), (l1 + l2) * (1 - 1e-6))
    # Unit vector normal to the arm direction, in the plane of the arm and ``bend``.
    bx, by, bz = bend
    dot = bx * ux + by * uy + bz * uz
    nx, ny, nz = bx - dot * ux, by - dot * uy, bz - dot * uz
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    if norm < 1e-9:
        nx, ny, nz, norm = 1.0, 0.0, 0.0, 1.0
    a = (l1 * l1 - l2 * l2 + d * d) / (2 * d)
    h = math.sqrt(max(l1 * l1 - a * a, 0.0))
    return (
        shoulder[0] + a * ux + h * nx / norm,
        shoulder[1] + a * uy + h * ny / norm,
        shoulder[2] + a * uz + h * nz / norm,
    )


def segment_pose(start: Sequence[float], end: Sequence[float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Pose of a body whose local z axis runs from ``start`` to ``end``, centred between them.

    :param start: first end point
    :param end: second end point
    :return: position and unit quaternion (w, x, y, z)
    """
    dx, dy, dz = end[0] - start[0], end[1] - start[1], end[2] - start[2]
    d = math.sqrt(dx * dx + dy * dy + dz * dz) or 1.0
    vx, vy, vz = dx / d, dy / d, dz / d
    # Half-way quaternion rotating +z onto v.
    w, x, y = 1.0 + vz, -vy, vx
    n = math.sqrt(w * w + x * x + y * y)
    quat = (0.0, 1.0, 0.0, 0.0) if n < 1e-9 else (w / n, x / n, y / n, 0.0)
    pos = ((start[0] + end[0]) / 2, (start[1] + end[1]) / 2, (start[2] + end[2]) / 2)
    return pos, quat


def _arm_xml(spec: SceneSpec, rgba: str) -> str:
    wrist = (spec.hand_start[0], spec.hand_start[1], spec.hand_start[2] + spec.wrist_length)
    elbow = arm_elbow(spec.arm_base, wrist, spec.arm_lengths, spec.arm_bend)
    radius = 0.012
    lines = [
        f'    <geom name="arm_base" type="cylinder" size="0.05 {_fmt(spec.arm_base[2] / 2)}" '
        f'pos="{_fmt(spec.arm_base[0], spec.arm_base[1], spec.arm_base[2] / 2)}" rgba="{rgba}"/>'
    ]
    for name, (a, b), length in (
        ("upper_arm", (spec.arm_base, elbow), spec.arm_lengths[0]),
        ("forearm", (elbow, wrist), spec.arm_lengths[1]),
    ):
        pos, quat = segment_pose(a, b)
        lines.append(
            f'    <body name="{name}" mocap="true" pos="{_fmt(*pos)}" quat="{_fmt(*quat)}">\n'
            f'      <geom name="{name}" type="capsule" size="{_fmt(radius, length / 2)}" rgba="{rgba}"/>\n'
            "    </body>"
        )
    return "\n".join(lines)


def _hand_xml(spec: SceneSpec, c: dict[str, str]) -> str:
    r = spec.hand_radius
    wl = spec.wrist_length
    if spec.task == "pusher":
        # Seen from above the forearm ends over the fingertip: a cap in the hand colour on top of the
        # wrist keeps the hand position visible in every frame.
        tip = (
            f'<geom name="hand_tip" type="cylinder" size="{_fmt(r, 0.015)}" rgba="{c["hand"]}"/>\n'
            f'      <geom name="hand_cap" type="sphere" size="{_fmt(0.9 * r)}" pos="0 0 {_fmt(wl)}" rgba="{c["hand"]}"/>'
        )
        wrist_radius = 0.3 * r
    elif spec.task == "door":
        tip = f'<geom name="hand_tip" type="sphere" size="{_fmt(r)}" rgba="{c["hand"]}"/>'
        wrist_radius = 0.5 * r
    else:  # pickup: an open two-finger gripper around the grasp point (the body origin)
        s = spec.sphere_radius
        fy, fz = s + 0.009, 0.03
        tip = (
            f'<geom name="finger_left" type="box" size="0.012 0.006 {_fmt(fz)}" pos="0 {_fmt(-fy)} 0.01" '
            f'rgba="{c["hand"]}"/>\n'
            f'      <geom name="finger_right" type="box" size="0.012 0.006 {_fmt(fz)}" pos="0 {_fmt(fy)} 0.01" '
            f'rgba="{c["hand"]}"/>\n'
            f'      <geom name="palm" type="box" size="0.014 {_fmt(fy + 0.006)} 0.008" pos="0 0 {_fmt(0.01 + fz)}" '
            f'rgba="{c["hand"]}"/>'
        )
        wrist_radius = 0.012
    wrist_from = 0.048 if spec.task == "pickup" else 0.0
    return (
        f'    <body name="hand" pos="{_fmt(*spec.hand_start)}" gravcomp="1">\n'
        '      <freejoint name="hand_free"/>\n'
        '      <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>\n'
        f"      {tip}\n"
        f'      <geom name="wrist" type="capsule" fromto="0 0 {_fmt(wrist_from)} 0 0 {_fmt(wl)}" '
        f'size="{_fmt(wrist_radius)}" rgba="{c["arm"]}"/>\n'
        '      <site name="grasp_site" size="0.005" group="4"/>\n'
        "    </body>\n"
        f'    <body name="hand_target" mocap="true" pos="{_fmt(*spec.hand_start)}">\n'
        '      <site name="hand_target_site" size="0.006" rgba="0 1 0 0.5" group="4"/>\n'
        "    </body>"
    )


def _object_xml(spec: SceneSpec, c: dict[str, str]) -> tuple[str, str, str]:
    """Worldbody XML, contact pairs and equality constraints of the task's object."""
    if spec.task == "pusher":
        (xl, yl), (xh, yh) = spec.puck_low, spec.puck_high
        r, hh = spec.puck_radius, spec.puck_half_height
        # The puck's slide ranges keep it in the App. D box; the walls only show where that box ends.
        wall_x, wall_y, t = xh + r + 0.01, yh + r + 0.01, 0.01
        walls = "\n".join(
            f'    <geom name="wall_{i}" type="box" size="{_fmt(*size)}" pos="{_fmt(*pos)}" rgba="{c["wall"]}"/>'
            for i, (size, pos) in enumerate(
                [
                    ((wall_x + t, t, 0.02), (0, wall_y + t, 0.02)),
                    ((wall_x + t, t, 0.02), (0, -wall_y - t, 0.02)),
                    ((t, wall_y + t, 0.02), (wall_x + t, 0, 0.02)),
                    ((t, wall_y + t, 0.02), (-wall_x - t, 0, 0.02)),
                ]
            )
        )
        body = (
            f"{walls}\n"
            f'    <body name="puck" pos="0 0 {_fmt(hh + 0.001)}">\n'
            f'      <joint name="puck_x" type="slide" axis="1 0 0" range="{_fmt(xl, xh)}" '
            f'damping="{_fmt(spec.puck_damping)}"/>\n'
            f'      <joint name="puck_y" type="slide" axis="0 1 0" range="{_fmt(yl, yh)}" '
            f'damping="{_fmt(spec.puck_damping)}"/>\n'
            f'      <geom name="puck" type="cylinder" size="{_fmt(r, hh)}" mass="0.1" rgba="{c["object"]}"/>\n'
            '      <site name="object_site" size="0.005" group="4"/>\n'
            "    </body>"
        )
        return body, '    <pair geom1="hand_tip" geom2="puck"/>', ""
    if spec.task == "door":
        hx, hy = spec.door_hinge
        w, th, h = spec.door_size
        s0, s1 = spec.handle_span
        dep, zh = spec.handle_depth, spec.handle_height
        body = (
            # Frame posts either side of the door.
            f'    <geom name="post_hinge" type="box" size="0.012 0.02 {_fmt(h / 2 + 0.02)}" '
            f'pos="{_fmt(hx + 0.014, hy + th, h / 2 + 0.02)}" rgba="{c["wall"]}"/>\n'
            f'    <geom name="post_latch" type="box" size="0.012 0.02 {_fmt(h / 2 + 0.02)}" '
            f'pos="{_fmt(hx - w - 0.014, hy + th, h / 2 + 0.02)}" rgba="{c["wall"]}"/>\n'
            f'    <geom name="lintel" type="box" size="{_fmt(w / 2 + 0.026)} 0.02 0.012" '
            f'pos="{_fmt(hx - w / 2, hy + th, h + 0.052)}" rgba="{c["wall"]}"/>\n'
            f'    <body name="door" pos="{_fmt(hx, hy, 0)}">\n'
            # Positive angles open the door towards the robot (-y), App. D range [0, 0.83].
            f'      <joint name="door_hinge" type="hinge" axis="0 0 1" range="0 {_fmt(spec.door_max_angle)}" '
            f'damping="{_fmt(spec.door_damping)}" frictionloss="0.01" armature="0.001"/>\n'
            f'      <geom name="door_panel" type="box" size="{_fmt(w / 2, th / 2, h / 2)}" '
            f'pos="{_fmt(-w / 2, th / 2, h / 2 + 0.002)}" mass="0.5" rgba="{c["object"]}"/>\n'
            f'      <geom name="handle_near" type="capsule" size="0.008" fromto="{_fmt(-s0, 0, zh, -s0, -dep, zh)}" '
            f'mass="0.01" rgba="{c["handle"]}"/>\n'
            f'      <geom name="handle_far" type="capsule" size="0.008" fromto="{_fmt(-s1, 0, zh, -s1, -dep, zh)}" '
            f'mass="0.01" rgba="{c["handle"]}"/>\n'
            f'      <geom name="handle_bar" type="capsule" size="0.01" fromto="{_fmt(-s0, -dep, zh, -s1, -dep, zh)}" '
            f'mass="0.01" rgba="{c["handle"]}"/>\n'
            f'      <site name="object_site" pos="{_fmt(-(s0 + s1) / 2, -dep, zh)}" size="0.005" group="4"/>\n'
            "    </body>"
        )
        pairs = "\n".join(
            f'    <pair geom1="hand_tip" geom2="{g}"/>' for g in ("door_panel", "handle_bar", "handle_near", "handle_far")
        )
        return body, pairs, ""
    if spec.task == "pickup":
        a, s = spec.cube_half_size, spec.sphere_radius
        _y0, _z0 = spec.object_start
        body = (
            f'    <body name="object" pos="{_fmt(spec.object_x, 0, 0)}">\n'
            # x is fixed for the object and the arm (App. D): the cube slides in y and z only.
            f'      <joint name="object_y" type="slide" axis="0 1 0" range="-0.08 0.08" damping="0.05" ref="0"/>\n'
            f'      <joint name="object_z" type="slide" axis="0 0 1" range="0 0.3" damping="0.05" ref="0"/>\n'
            f'      <geom name="cube" type="box" size="{_fmt(a, a, a)}" mass="0.05" rgba="{c["wall"]}"/>\n'
            f'      <geom name="object_sphere" type="sphere" size="{_fmt(s)}" mass="0" rgba="{c["object"]}"/>\n'
            '      <site name="object_site" size="0.005" group="4"/>\n'
            "    </body>"
        )
        # "Magnetic" grasp: a connect constraint between the grasp point and the cube centre that the
        # env switches on and off through eq_active (saved and restored with the state).
        equality = '    <connect name="grasp" site1="grasp_site" site2="object_site" active="false" solref="0.01 1"/>'
        return body, '    <pair geom1="cube" geom2="table"/>', equality
    raise ValueError(f"Unknown scene task {spec.task!r}: expected 'pusher', 'door' or 'pickup'")


def build_scene_xml(spec: SceneSpec) -> str:
    """Generate the MJCF of a scene.

    :param spec: the scene geometry
    :return: the XML string (compile it with ``mujoco.MjModel.from_xml_string`` or
        :func:`load_scene_model`)
    """
    c = {key: _fmt(*value) for key, value in spec.colors.items()}
    cam_pos, cam_right, cam_up = _camera_frame(spec.camera)
    tx, ty = spec.table_half_size
    obj, pairs, equality = _object_xml(spec, c)
    fovy = _fmt(spec.camera.get("fovy", 45))
    if spec.task == "pusher":
        backdrop = ""
    else:  # side views: a backdrop behind the workspace instead of the empty background
        az = math.radians(spec.camera["azimuth"])
        look = np.asarray(spec.camera["lookat"], dtype=float)
        centre = look + 0.45 * np.array([math.cos(az), math.sin(az), 0.0])
        backdrop = (
            f'    <geom name="backdrop" type="box" size="0.6 0.005 0.5" pos="{_fmt(*centre[:2], 0.2)}" '
            f'euler="0 0 {_fmt(az + math.pi / 2)}" rgba="{c["backdrop"]}"/>'
        )
    return f"""<mujoco model="skewfit_{spec.name}">
  <!-- Generated by sb3_skewfit.envs.tabletop.model_builder.build_scene_xml; edit the SceneSpec, not this file. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_fmt(spec.timestep)}" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480" fovy="{fovy}"/>
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="6" numquads="1"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <default>
    <!-- Collisions are listed explicitly in <contact>; nothing else collides. -->
    <geom contype="0" conaffinity="0" condim="3" friction="0.8 0.005 0.0001"/>
    <site rgba="1 1 0 0.5"/>
  </default>
  <worldbody>
    <light name="sun" directional="true" castshadow="false" pos="0 0 2" dir="0.2 0.3 -1" diffuse="0.35 0.35 0.35"/>
    <camera name="main" pos="{_fmt(*cam_pos)}" xyaxes="{_fmt(*cam_right, *cam_up)}" fovy="{fovy}"/>
    <geom name="table" type="box" size="{_fmt(tx, ty, 0.02)}" pos="0 0 -0.02" rgba="{c["table"]}"/>
{backdrop}
{_arm_xml(spec, c["arm"])}
{_hand_xml(spec, c)}
{obj}
    <!-- Goal markers for human viewing; every site is hidden in the observation images. -->
    <body name="hand_goal_marker" mocap="true" pos="{_fmt(*spec.hand_start)}">
      <site name="hand_goal" type="sphere" size="0.012" rgba="0.2 0.9 0.2 0.6" group="1"/>
    </body>
    <body name="object_goal_marker" mocap="true" pos="0 0 -1">
      <site name="object_goal" type="sphere" size="0.018" rgba="0.9 0.9 0.2 0.6" group="1"/>
    </body>
  </worldbody>
  <equality>
    <!-- The hand follows its mocap target through a stiff weld (hand position control). -->
    <weld name="hand_weld" body1="hand_target" body2="hand" relpose="0 0 0 1 0 0 0" solref="0.01 1"/>
{equality}
  </equality>
  <contact>
{pairs}
  </contact>
</mujoco>
"""


def load_scene_model(spec: SceneSpec | None = None, model_path: str | os.PathLike | None = None) -> mujoco.MjModel:
    """Compile a scene from its spec or from an MJCF file.

    :param spec: the scene to build (ignored if ``model_path`` is given)
    :param model_path: an MJCF file to load instead (e.g. an edited copy of an asset)
    :return: the compiled model
    :raises SceneCompileError: naming the scene or file and MuJoCo's message
    """
    if model_path is not None:
        try:
            return mujoco.MjModel.from_xml_path(os.fspath(model_path))
        except Exception as exc:
            message = " ".join(str(exc).split())
            raise SceneCompileError(f"MuJoCo could not compile scene file {os.fspath(model_path)!r}: {message}") from exc
    if spec is None:
        raise ValueError("load_scene_model needs a SceneSpec or a model_path")
    try:
        return mujoco.MjModel.from_xml_string(build_scene_xml(spec))
    except SceneCompileError:
        raise
    except Exception as exc:
        raise SceneCompileError(f"MuJoCo could not compile scene {spec.name!r}: {' '.join(str(exc).split())}") from exc
