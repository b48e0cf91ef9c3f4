"""Tabletop goal scenes of the paper (App. D): Visual Pusher, Visual Door, Visual Pickup.

The original tasks ran a Sawyer arm in mujoco-py; they are rebuilt here for the official ``mujoco``
bindings from ONE parametrised MJCF builder, :func:`build_scene_xml`, driven by a
:class:`SceneSpec`. Every scene has

- a table whose top is the plane ``z = 0`` and whose workspace is centred on the origin (App. D);
- a hand: a free body without gravity, welded to a mocap target that the action moves (a position
  controller, as the Sawyer's end-effector control in App. D), so contacts can stop it;
- a visible two-link arm following the hand (kinematic capsules computed by inverse kinematics,
  no collisions) so that the frames contain the occlusions of a real arm;
- one object: a puck (pusher), a hinged door with a hook handle (door) or a cube with an
  intangible sphere around it (pickup, App. D);
- a camera ``"main"`` framing the workspace for 48 x 48 images, no shadows, low tessellation.

The environments are state-based goal environments (``observation``/``achieved_goal``/
``desired_goal`` vectors, a vectorised ``compute_reward`` and the paper's metrics in ``info``).
Episodes end only by the time limit of the registration (``terminated`` is always ``False``), as
relabelled goals reuse the stored ``done`` flags. The image variants are
:class:`sb3_skewfit.wrappers.ImageGoalWrapper` around these.

The default XML of each scene is written to ``sb3_skewfit/envs/assets/<name>.xml`` by
:func:`write_scene_assets` for inspection; at run time the model is built from the spec.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

ASSET_DIR = Path(__file__).resolve().parent / "assets"

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class SceneCompileError(ValueError):
    """MuJoCo could not compile a scene (the message names the scene or file and MuJoCo's error)."""


# ---------------------------------------------------------------------------------------------
# Scene description and MJCF builder
# ---------------------------------------------------------------------------------------------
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
        y0, z0 = spec.object_start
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
  <!-- Generated by sb3_skewfit.envs.scenes.build_scene_xml; edit the SceneSpec, not this file. -->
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


# Default scenes. Boxes follow App. D; cameras were chosen so that the workspace fills a 48 x 48 frame.
PUSHER_SCENE = SceneSpec(
    name="pusher",
    task="pusher",
    # Hand motion box: the puck box grown by the hand radius, so the hand can get behind the puck.
    hand_low=(-0.17, -0.12, 0.016),
    hand_high=(0.17, 0.12, 0.016),
    hand_start=(0.0, -0.1, 0.016),
    camera={"lookat": (0.0, 0.0, 0.0), "distance": 0.58, "azimuth": 90.0, "elevation": -80.0},
    table_half_size=(0.35, 0.35),
    # A low SCARA-like arm from the side: it hides the table only where it lies, not the puck's start.
    arm_base=(0.45, 0.1, 0.136),
    arm_lengths=(0.35, 0.35),
    wrist_length=0.12,
    arm_bend=(0.0, -1.0, 0.0),
)

DOOR_SCENE = SceneSpec(
    name="door",
    task="door",
    # App. D: a 5 x 20 x 15 cm hand box in x, y, z.
    hand_low=(-0.025, -0.1, 0.05),
    hand_high=(0.025, 0.1, 0.2),
    hand_start=(0.0, -0.05, 0.15),
    camera={"lookat": (0.0, 0.02, 0.11), "distance": 0.6, "azimuth": 30.0, "elevation": -30.0},
    table_half_size=(0.3, 0.3),
    hand_radius=0.02,
    arm_base=(-0.05, -0.4, 0.25),
    arm_lengths=(0.3, 0.3),
    wrist_length=0.1,
)

PICKUP_SCENE = SceneSpec(
    name="pickup",
    task="pickup",
    # App. D: hand and object in a 10 cm (y) x 13 cm (z) box, x fixed; z is the grasp point height.
    hand_low=(0.0, -0.05, 0.02),
    hand_high=(0.0, 0.05, 0.15),
    hand_start=(0.0, 0.0, 0.12),
    camera={"lookat": (0.0, 0.0, 0.09), "distance": 0.33, "azimuth": 180.0, "elevation": -8.0},
    table_half_size=(0.2, 0.25),
    arm_base=(-0.1, -0.3, 0.3),
    arm_lengths=(0.25, 0.25),
    wrist_length=0.1,
)

SCENES: dict[str, SceneSpec] = {s.name: s for s in (PUSHER_SCENE, DOOR_SCENE, PICKUP_SCENE)}


def write_scene_assets(directory: str | os.PathLike | None = None, scenes: Sequence[SceneSpec] | None = None) -> list[Path]:
    """Write the default XML of each scene (``<directory>/<name>.xml``) so users can inspect them.

    :param directory: target folder (default: ``sb3_skewfit/envs/assets``)
    :param scenes: the scenes to write (default: all of :data:`SCENES`)
    :return: the written paths
    """
    out = Path(directory) if directory is not None else ASSET_DIR
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for spec in scenes or SCENES.values():
        path = out / f"{spec.name}.xml"
        path.write_text(build_scene_xml(spec))
        paths.append(path)
    return paths


# ---------------------------------------------------------------------------------------------
# Goal environments
# ---------------------------------------------------------------------------------------------
class TabletopGoalEnv(gym.Env):
    """Base class of the tabletop goal environments: hand control, goals, rewards, metrics.

    Goal vectors are ``achieved_goal`` = the task state (hand and object coordinates, App. D). The
    ``desired_goal`` space is the box of reachable states; the environment's own goals are drawn
    from the App. D goal boxes (:meth:`sample_goal`), and :meth:`set_goal` accepts any state in the
    ``desired_goal`` space.

    :param scene: the scene geometry (default: the class's scene)
    :param model_path: load this MJCF file instead of building the scene (same names required)
    :param frame_skip: physics steps per env step
    :param action_scale: hand displacement (m) commanded by an action of 1 on one axis
    :param reward_type: ``"dense"``: minus the Euclidean distance between the goal vectors (the
        state analogue of the latent-distance reward of RIG); ``"metric"``: minus the task metric
        (``puck_distance``, ``angle_difference``, ``object_distance``); ``"sparse"``: -1 unless
        the task metric is below ``success_threshold``, else 0
    :param success_threshold: task-metric threshold of ``info["is_success"]``
    :param render_mode: ``None`` or ``"rgb_array"`` (``render()`` draws the main camera with the
        goal markers)
    :param render_size: (width, height) of ``render()`` frames
    :param settle_goals: correct the env's own goals at reset into states the simulator holds
        (:meth:`settle_goal`), as the presampled goal sets are
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}
    default_scene: ClassVar[SceneSpec]
    #: Task-specific default of ``success_threshold`` and name of the paper's metric.
    default_success_threshold: ClassVar[float]
    metric_name: ClassVar[str]
    #: Which world axes (0 x, 1 y, 2 z) the action moves the hand along.
    controlled_axes: ClassVar[tuple[int, ...]]
    default_action_scale: ClassVar[float] = 0.02

    def __init__(
        self,
        *,
        scene: SceneSpec | None = None,
        model_path: str | os.PathLike | None = None,
        frame_skip: int = 10,
        action_scale: float | None = None,
        reward_type: str = "dense",
        success_threshold: float | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (256, 256),
        settle_goals: bool = True,
    ) -> None:
        if reward_type not in ("dense", "metric", "sparse"):
            raise ValueError(f"reward_type must be 'dense', 'metric' or 'sparse', got {reward_type!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if frame_skip < 1:
            raise ValueError(f"frame_skip must be >= 1, got {frame_skip}")
        self.scene = scene if scene is not None else self.default_scene
        self.model_path = model_path
        self.model = load_scene_model(self.scene, model_path)
        self.data = mujoco.MjData(self.model)
        self.frame_skip = int(frame_skip)
        self.action_scale = float(self.default_action_scale if action_scale is None else action_scale)
        self.reward_type = reward_type
        self.success_threshold = float(
            self.default_success_threshold if success_threshold is None else success_threshold
        )
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self.settle_goals = bool(settle_goals)
        self._viewer = None

        m = self.model
        self._hand_body = self._id(mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._hand_qpos = int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "hand_free")])
        self._hand_qvel = int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, "hand_free")])
        self._target_mocap = self._mocap_id("hand_target")
        self._link_mocaps = [self._mocap_id("upper_arm"), self._mocap_id("forearm")]
        self._marker_mocaps = (self._mocap_id("hand_goal_marker"), self._mocap_id("object_goal_marker"))
        self.hand_low = np.array(self.scene.hand_low, dtype=np.float64)
        self.hand_high = np.array(self.scene.hand_high, dtype=np.float64)
        self._axes = list(self.controlled_axes)
        self._setup_task()

        self.action_space = self._make_action_space()
        goal_box = spaces.Box(self.state_low.astype(np.float32), self.state_high.astype(np.float32), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(self.obs_low.astype(np.float32), self.obs_high.astype(np.float32), dtype=np.float32),
                "achieved_goal": goal_box,
                "desired_goal": goal_box,
            }
        )
        self.goal = self.initial_state().copy()
        self._reset_simulation()

    # --- per-task hooks -------------------------------------------------------------------
    def _setup_task(self) -> None:
        """Look up object ids; set ``state_low/high``, ``obs_low/high``, ``goal_low/high``."""
        raise NotImplementedError

    def _make_action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(len(self.controlled_axes),), dtype=np.float32)

    def initial_state(self) -> np.ndarray:
        """:return: the goal-space state the episode starts from"""
        raise NotImplementedError

    def achieved_state(self) -> np.ndarray:
        """:return: the current task state as a float64 goal vector"""
        raise NotImplementedError

    def _observation_vector(self, achieved: np.ndarray) -> np.ndarray:
        return achieved

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        """Write a goal-space state into ``data`` (hand, object, arm; zero velocities), no stepping.

        :param data: the simulation data (of this env's model)
        :param state: a goal vector
        """
        raise NotImplementedError

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """Draw a goal from the App. D goal boxes.

        :param rng: random generator (default: the env's ``np_random``)
        :return: a float64 goal vector
        """
        raise NotImplementedError

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        """Task metrics over any batch dimensions (the last axis is the goal vector).

        :param achieved: achieved goal vectors
        :param desired: desired goal vectors
        :return: metric name -> array over the batch dimensions
        """
        raise NotImplementedError

    def _object_marker(self, goal: np.ndarray) -> Sequence[float] | None:
        return None

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        """Full 3D hand position of a goal vector."""
        raise NotImplementedError

    def _settle_action(self, goal: np.ndarray) -> np.ndarray:
        return np.zeros(self.action_space.shape, dtype=np.float32)

    def _before_physics(self, action: np.ndarray) -> None:
        """Task-specific use of the action (e.g. the pickup grasp)."""

    # --- shared machinery ----------------------------------------------------------------
    def _id(self, obj_type: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, obj_type, name)
        if i < 0:
            where = f"scene file {os.fspath(self.model_path)!r}" if self.model_path else f"scene {self.scene.name!r}"
            kind = str(obj_type).split("mjOBJ_")[-1].lower()
            raise ValueError(f"{where} has no {kind} named {name!r}, which {type(self).__name__} needs")
        return i

    def _mocap_id(self, body: str) -> int:
        return int(self.model.body_mocapid[self._id(mujoco.mjtObj.mjOBJ_BODY, body)])

    @property
    def hand_position(self) -> np.ndarray:
        """Current 3D hand position (a copy)."""
        return self.data.qpos[self._hand_qpos : self._hand_qpos + 3].copy()

    def _write_hand(self, data: mujoco.MjData, pos: Sequence[float]) -> None:
        q, v = self._hand_qpos, self._hand_qvel
        data.qpos[q : q + 3] = pos
        data.qpos[q + 3 : q + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[v : v + 6] = 0.0
        data.mocap_pos[self._target_mocap] = pos
        data.mocap_quat[self._target_mocap] = (1.0, 0.0, 0.0, 0.0)
        self._update_arm(data, pos)

    def _update_arm(self, data: mujoco.MjData, hand: Sequence[float]) -> None:
        spec = self.scene
        wrist = (float(hand[0]), float(hand[1]), float(hand[2]) + spec.wrist_length)
        elbow = arm_elbow(spec.arm_base, wrist, spec.arm_lengths, spec.arm_bend)
        for mocap, (a, b) in zip(self._link_mocaps, ((spec.arm_base, elbow), (elbow, wrist))):
            pos, quat = segment_pose(a, b)
            data.mocap_pos[mocap] = pos
            data.mocap_quat[mocap] = quat

    def _clip_hand(self, pos: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(pos, self.hand_low), self.hand_high)

    def _simulate(self, action: np.ndarray) -> None:
        """One env step of physics: move the hand target, step, refresh the visible arm."""
        hand = self.data.qpos[self._hand_qpos : self._hand_qpos + 3]
        # The target is relative to where the hand is, not to the previous target, so a blocked hand
        # does not wind up force against an obstacle; uncontrolled axes are held at the box.
        target = self._clip_hand(hand + 0.0)
        target[self._axes] = hand[self._axes] + self.action_scale * action[: len(self._axes)]
        self.data.mocap_pos[self._target_mocap] = self._clip_hand(target)
        self._before_physics(action)
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._update_arm(self.data, self.data.qpos[self._hand_qpos : self._hand_qpos + 3])

    def _reset_simulation(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.write_state(self.data, self.initial_state())
        mujoco.mj_forward(self.model, self.data)

    def _check_goal(self, goal: Any) -> np.ndarray:
        goal = np.asarray(goal, dtype=np.float64)
        low, high = self.state_low, self.state_high
        if goal.shape != low.shape:
            raise ValueError(f"Goal must have shape {low.shape}, got {goal.shape} ({goal.tolist()})")
        if not np.all(np.isfinite(goal)) or np.any(goal < low - 1e-6) or np.any(goal > high + 1e-6):
            raise ValueError(
                f"Goal {np.round(goal, 6).tolist()} is outside the goal space of {type(self).__name__}: "
                f"low {np.round(low, 6).tolist()}, high {np.round(high, 6).tolist()}"
            )
        return np.clip(goal, low, high)

    def set_goal(self, goal: Any) -> None:
        """Pursue ``goal`` for the rest of the episode.

        :param goal: a state in the ``desired_goal`` space
        :raises ValueError: naming the goal and the box if it lies outside the goal space
        """
        self.goal = self._check_goal(goal)
        self.data.mocap_pos[self._marker_mocaps[0]] = self._hand_of(self.goal)
        marker = self._object_marker(self.goal)
        self.data.mocap_pos[self._marker_mocaps[1]] = marker if marker is not None else (0.0, 0.0, -1.0)

    def settle_goal(self, goal: Any, n_steps: int = 10) -> np.ndarray:
        """Make a goal a state the simulator really holds: write it, hold the hand still for
        ``n_steps`` env steps (grasping for lifted pickup goals), read the resulting state.

        The simulation is restored afterwards and the result does not depend on the current state.

        :param goal: a goal vector
        :param n_steps: env steps to simulate
        :return: the settled goal vector
        """
        goal = self._check_goal(goal)
        saved = get_sim_state(self.model, self.data)
        try:
            mujoco.mj_resetData(self.model, self.data)
            self.write_state(self.data, goal)
            mujoco.mj_forward(self.model, self.data)
            action = self._settle_action(goal)
            for _ in range(n_steps):
                self._simulate(action)
            return np.clip(self.achieved_state(), self.state_low, self.state_high)
        finally:
            set_sim_state(self.model, self.data, saved)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Reward for goal vectors with any batch dimensions (see ``reward_type``).

        :param achieved_goal: achieved goals, shape ``(..., goal_dim)``
        :param desired_goal: desired goals, same shape
        :param info: unused (kept for the goal-env signature)
        :return: rewards, shape ``(...)``
        """
        achieved_goal = np.asarray(achieved_goal, dtype=np.float64)
        desired_goal = np.asarray(desired_goal, dtype=np.float64)
        if self.reward_type == "dense":
            return -np.linalg.norm(achieved_goal - desired_goal, axis=-1)
        metric = self.goal_metrics(achieved_goal, desired_goal)[self.metric_name]
        if self.reward_type == "metric":
            return -metric
        return -(metric > self.success_threshold).astype(np.float64)

    def compute_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """``info["is_success"]`` for goal vectors with any batch dimensions: the task metric below
        ``success_threshold``; shape ``(...)``, float as in ``info``."""
        metric = self.goal_metrics(np.asarray(achieved_goal, dtype=np.float64), np.asarray(desired_goal, dtype=np.float64))
        return (np.asarray(metric[self.metric_name]) < self.success_threshold).astype(np.float64)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False``: episodes end by the time limit only."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Always ``False`` here: the registration's ``TimeLimit`` truncates."""
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def _info(self, achieved: np.ndarray) -> dict[str, Any]:
        info = {key: float(value) for key, value in self.goal_metrics(achieved, self.goal).items()}
        info["is_success"] = float(info[self.metric_name] < self.success_threshold)
        return info

    def _get_obs(self, achieved: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "observation": np.clip(self._observation_vector(achieved), self.obs_low, self.obs_high).astype(np.float32),
            "achieved_goal": achieved.astype(np.float32),
            "desired_goal": self.goal.astype(np.float32),
        }

    def _keep_state_on_reset(self, seed: int | None, options: dict[str, Any] | None) -> bool:
        return False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: reset the simulation (unless the task is reset-free) and draw a goal.

        :param seed: seed of the env's random generator
        :param options: ``{"goal": vector}`` to start with a given goal instead of a sampled one;
            door: ``{"reinitialise": True}`` to restart from the initial state
        :return: observation and info
        """
        super().reset(seed=seed)
        options = options or {}
        if not self._keep_state_on_reset(seed, options):
            self._reset_simulation()
        if "goal" in options:
            self.set_goal(options["goal"])
        else:
            goal = self.sample_goal()
            self.set_goal(self.settle_goal(goal) if self.settle_goals else goal)
        achieved = np.clip(self.achieved_state(), self.state_low, self.state_high)
        return self._get_obs(achieved), self._info(achieved)

    def step(self, action: np.ndarray):
        """Move the hand by ``action * action_scale`` (clipped to the hand box) and simulate.

        :param action: values in [-1, 1] (clipped)
        :return: observation, reward, terminated (always ``False``), truncated (``False``; the time
            limit wrapper truncates), info with the task metrics and ``is_success``
        """
        action = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        self._simulate(action)
        achieved = np.clip(self.achieved_state(), self.state_low, self.state_high)
        obs = self._get_obs(achieved)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None))
        return obs, reward, False, False, self._info(achieved)

    def render(self) -> np.ndarray | None:
        """:return: an RGB frame of the main camera with the goal markers (``render_mode="rgb_array"``)"""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        if self._viewer is None:
            from sb3_skewfit.rendering import OffscreenRenderer

            self._viewer = OffscreenRenderer(
                self.model, *self.render_size, camera="main", hide_sites=False, low_tessellation=False
            )
            self._viewer.option.sitegroup[:] = 0
            self._viewer.option.sitegroup[1] = 1
        return self._viewer.render(self.data)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def goal_adapter(self):
        """:return: the :class:`sb3_skewfit.wrappers.SceneGoalAdapter` of this env"""
        from sb3_skewfit.wrappers import SceneGoalAdapter

        return SceneGoalAdapter(self)


def get_sim_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """:return: the full integration state (``mjSTATE_INTEGRATION``: time, qpos, qvel, act,
    warm start, controls, applied forces, ``eq_active``, mocap poses, user data, plugin state)"""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec), dtype=np.float64)
    mujoco.mj_getState(model, data, state, spec)
    return state


def set_sim_state(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray) -> None:
    """Restore a state from :func:`get_sim_state` bit-exactly and recompute the derived quantities."""
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)


class PusherEnv(TabletopGoalEnv):
    """Pusher (App. D "Visual Pusher", state-based): push a puck to a goal position.

    - Action: ``(dx, dy)`` in [-1, 1], a hand displacement of up to ``action_scale`` (3 cm) per step.
    - State / goal vector: ``(hand x, hand y, puck x, puck y)``.
    - Goals: hand in a 10 x 10 cm box, puck in a 30 x 20 cm box, both centred on the origin
      (App. D), drawn without hand-puck overlap. The hand moves in a larger box (the puck box grown
      by the hand radius) so it can get behind the puck anywhere in its box.
    - Reset: hand at ``(0, -0.1)``, puck at the origin. Path length 50 (Table 3).
    - ``info``: ``puck_distance`` (the paper's metric, m), ``hand_distance``, ``is_success``
      (``puck_distance < 0.05`` by default).
    """

    default_scene = PUSHER_SCENE
    default_success_threshold = 0.05
    metric_name = "puck_distance"
    controlled_axes = (0, 1)
    default_action_scale = 0.03
    #: App. D goal boxes (centred on the origin).
    hand_goal_half_size = (0.05, 0.05)
    puck_goal_half_size = (0.15, 0.10)

    def _setup_task(self) -> None:
        m = self.model
        self._puck_qpos = [int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("puck_x", "puck_y")]
        self._puck_qvel = [int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("puck_x", "puck_y")]
        s = self.scene
        self.state_low = np.array([*self.hand_low[:2], *s.puck_low], dtype=np.float64)
        self.state_high = np.array([*self.hand_high[:2], *s.puck_high], dtype=np.float64)
        self.obs_low, self.obs_high = self.state_low, self.state_high
        hg, pg = np.array(self.hand_goal_half_size), np.array(self.puck_goal_half_size)
        self.goal_low = np.maximum(np.concatenate([-hg, -pg]), self.state_low)
        self.goal_high = np.minimum(np.concatenate([hg, pg]), self.state_high)

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start[:2], *self.scene.puck_start], dtype=np.float64)

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h], q[h + 1], q[self._puck_qpos[0]], q[self._puck_qpos[1]]])

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.array([state[0], state[1], self.scene.hand_start[2]])

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, self._hand_of(state))
        data.qpos[self._puck_qpos] = state[2:4]
        data.qvel[self._puck_qvel] = 0.0

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        min_gap = self.scene.hand_radius + self.scene.puck_radius
        while True:  # goals with the hand inside the puck are not states; redraw them
            goal = rng.uniform(self.goal_low, self.goal_high)
            if np.linalg.norm(goal[:2] - goal[2:]) >= min_gap:
                return goal

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "puck_distance": np.linalg.norm(diff[..., 2:4], axis=-1),
            "hand_distance": np.linalg.norm(diff[..., 0:2], axis=-1),
        }

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        return (goal[2], goal[3], 2 * self.scene.puck_half_height + 0.01)


class DoorEnv(TabletopGoalEnv):
    """Door (App. D "Visual Door", state-based): pull a door open to a goal angle with a hook handle.

    - Action: ``(dx, dy, dz)`` in [-1, 1], up to ``action_scale`` (2 cm) per step.
    - State / goal vector: ``(hand x, hand y, hand z, door angle)``; hand box 5 x 20 x 15 cm,
      angle in [0, 0.83] rad (App. D). The hand reaches behind the handle bar to pull the door
      towards itself and pushes the door to close it.
    - Reset-free (App. D): after the first reset, ``reset()`` keeps the hand and the door where
      they are and only draws a new goal. A reset with an explicit ``seed`` or with
      ``options={"reinitialise": True}`` restarts from the initial state (door closed).
      Pass ``reset_free=False`` to reset every episode. Path length 100 (Table 3).
    - ``info``: ``angle_difference`` (the paper's metric, rad), ``hand_distance``, ``is_success``
      (``angle_difference < 0.1`` by default).

    :param reset_free: keep the state across resets
    :param kwargs: see :class:`TabletopGoalEnv`
    """

    default_scene = DOOR_SCENE
    default_success_threshold = 0.1
    metric_name = "angle_difference"
    controlled_axes = (0, 1, 2)
    default_action_scale = 0.02

    def __init__(self, *, reset_free: bool = True, **kwargs: Any) -> None:
        self.reset_free = reset_free
        self._initialised = False
        super().__init__(**kwargs)

    def _setup_task(self) -> None:
        m = self.model
        joint = self._id(mujoco.mjtObj.mjOBJ_JOINT, "door_hinge")
        self._door_qpos = int(m.jnt_qposadr[joint])
        self._door_qvel = int(m.jnt_dofadr[joint])
        self.max_angle = float(m.jnt_range[joint][1])
        self.state_low = np.array([*self.hand_low, 0.0], dtype=np.float64)
        self.state_high = np.array([*self.hand_high, self.max_angle], dtype=np.float64)
        self.obs_low, self.obs_high = self.state_low, self.state_high
        self.goal_low, self.goal_high = self.state_low.copy(), self.state_high.copy()

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start, 0.0], dtype=np.float64)

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h], q[h + 1], q[h + 2], q[self._door_qpos]])

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.asarray(state[:3], dtype=np.float64)

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, state[:3])
        data.qpos[self._door_qpos] = state[3]
        data.qvel[self._door_qvel] = 0.0

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        return rng.uniform(self.goal_low, self.goal_high)

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "angle_difference": np.abs(diff[..., 3]),
            "hand_distance": np.linalg.norm(diff[..., 0:3], axis=-1),
        }

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        # Centre of the handle bar at the goal angle.
        s = self.scene
        r, dep = sum(s.handle_span) / 2, s.handle_depth
        c, si = math.cos(goal[3]), math.sin(goal[3])
        return (s.door_hinge[0] - r * c + dep * si, s.door_hinge[1] - r * si - dep * c, s.handle_height)

    def _keep_state_on_reset(self, seed: int | None, options: dict[str, Any]) -> bool:
        keep = self.reset_free and self._initialised and seed is None and not options.get("reinitialise", False)
        self._initialised = True
        return keep


class PickupEnv(TabletopGoalEnv):
    """Pickup (App. D "Visual Pickup", state-based): lift a cube to a goal position in the y-z plane.

    - Action: ``(dy, dz, grip)`` in [-1, 1]. The paper lists only y and z; the third dimension is
      the grasp of this implementation: while ``grip > 0`` a "magnetic" grasp (a MuJoCo connect
      constraint switched on through ``eq_active``) holds the cube at the grasp point, engaging
      when the cube centre is within ``grasp_radius`` of it; ``grip <= 0`` releases the cube.
      x is fixed for the hand and the cube (App. D).
    - State / goal vector: ``(hand y, hand z, cube y, cube z)``, hand and cube in a 10 cm (y) x
      13 cm (z) box; z of the hand is its grasp point. The observation adds the grasp flag.
    - Goals: 75% with the cube held in the air, 25% with the cube on the ground (App. D, for
      evaluation; the env uses the same mix for its own goals). Path length 50 (Table 3).
    - ``info``: ``object_distance`` (the paper's metric, m), ``hand_distance``, ``grasped``,
      ``is_success`` (``object_distance < 0.03`` by default).

    :param grasp_radius: engagement distance of the grasp (m)
    :param air_goal_fraction: fraction of goals with the cube in the air
    :param kwargs: see :class:`TabletopGoalEnv`
    """

    default_scene = PICKUP_SCENE
    default_success_threshold = 0.03
    metric_name = "object_distance"
    controlled_axes = (1, 2)
    default_action_scale = 0.02

    def __init__(self, *, grasp_radius: float = 0.03, air_goal_fraction: float = 0.75, **kwargs: Any) -> None:
        if not 0.0 <= air_goal_fraction <= 1.0:
            raise ValueError(f"air_goal_fraction must be in [0, 1], got {air_goal_fraction}")
        self.grasp_radius = float(grasp_radius)
        self.air_goal_fraction = float(air_goal_fraction)
        super().__init__(**kwargs)

    def _make_action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

    def _setup_task(self) -> None:
        m = self.model
        self._obj_qpos = [int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("object_y", "object_z")]
        self._obj_qvel = [int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("object_y", "object_z")]
        self._grasp_eq = self._id(mujoco.mjtObj.mjOBJ_EQUALITY, "grasp")
        s = self.scene
        self.rest_height = s.cube_half_size
        low = np.array([self.hand_low[1], self.hand_low[2], self.hand_low[1], self.rest_height], dtype=np.float64)
        high = np.array([self.hand_high[1], self.hand_high[2], self.hand_high[1], self.hand_high[2]], dtype=np.float64)
        # The cube can sink slightly into the table and be carried a little past the box edge.
        self.state_low = low - np.array([0.0, 0.0, 0.01, 0.005])
        self.state_high = high + np.array([0.0, 0.0, 0.01, 0.01])
        self.obs_low = np.append(self.state_low, 0.0)
        self.obs_high = np.append(self.state_high, 1.0)
        self.goal_low, self.goal_high = low, high

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start[1:], *self.scene.object_start], dtype=np.float64)

    @property
    def grasped(self) -> bool:
        """Whether the grasp constraint is engaged."""
        return bool(self.data.eq_active[self._grasp_eq])

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h + 1], q[h + 2], q[self._obj_qpos[0]], q[self._obj_qpos[1]]])

    def _observation_vector(self, achieved: np.ndarray) -> np.ndarray:
        return np.append(achieved, float(self.grasped))

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.array([self.scene.object_x, state[0], state[1]])

    def _in_air(self, state: np.ndarray) -> bool:
        return bool(state[3] > self.rest_height + 0.01)

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, self._hand_of(state))
        data.qpos[self._obj_qpos] = state[2:4]
        data.qvel[self._obj_qvel] = 0.0
        # A lifted cube is one that is held.
        data.eq_active[self._grasp_eq] = self._in_air(state)

    def _before_physics(self, action: np.ndarray) -> None:
        if action[2] <= 0.0:
            self.data.eq_active[self._grasp_eq] = 0
        elif not self.data.eq_active[self._grasp_eq]:
            q = self.data.qpos
            h = self._hand_qpos
            dy, dz = q[h + 1] - q[self._obj_qpos[0]], q[h + 2] - q[self._obj_qpos[1]]
            if dy * dy + dz * dz < self.grasp_radius**2:
                self.data.eq_active[self._grasp_eq] = 1

    def _settle_action(self, goal: np.ndarray) -> np.ndarray:
        return np.array([0.0, 0.0, 1.0 if self._in_air(goal) else -1.0], dtype=np.float32)

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        hand = rng.uniform(self.goal_low[:2], self.goal_high[:2])
        if rng.uniform() < self.air_goal_fraction:
            # Held in the air: the cube is at the grasp point, at least 3 cm above the table.
            hand[1] = rng.uniform(self.rest_height + 0.03, self.goal_high[1])
            return np.concatenate([hand, hand])
        # On the ground, released; the hand anywhere in its box.
        return np.array([hand[0], hand[1], rng.uniform(self.goal_low[2], self.goal_high[2]), self.rest_height])

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "object_distance": np.linalg.norm(diff[..., 2:4], axis=-1),
            "hand_distance": np.linalg.norm(diff[..., 0:2], axis=-1),
        }

    def _info(self, achieved: np.ndarray) -> dict[str, Any]:
        info = super()._info(achieved)
        info["grasped"] = self.grasped
        return info

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        return (self.scene.object_x, goal[2], goal[3])
