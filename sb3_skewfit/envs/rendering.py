"""Fast offscreen rendering of MuJoCo scenes at the small image sizes of the paper (48 x 48, App. C.5).

A 48 x 48 frame is cheap with Mesa's software rasteriser if the expensive parts of MuJoCo's
default pipeline are switched off (benchmarks/RESULTS.md measures it): shadow passes, multisampling, reflections, skybox,
fog, haze, and a full-size offscreen buffer. :class:`OffscreenRenderer` does all of that, creates its
OpenGL context lazily (so that a ``SubprocVecEnv`` worker gets its own context instead of a copy of
the parent's) and refreshes the kinematics before every frame.

The backend is chosen by ``MUJOCO_GL`` when ``mujoco`` is first imported; ``import sb3_skewfit``
sets ``MUJOCO_GL=egl`` unless the user chose another backend.
"""

from __future__ import annotations

import atexit
import os
import sys
import weakref
from collections.abc import Mapping
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

#: A camera: ``None`` (MuJoCo's default free camera), a camera name or id from the model, or a dict
#: with the free-camera keys ``lookat``, ``distance``, ``azimuth``, ``elevation``.
CameraSpec = None | str | int | Mapping[str, Any]

_FREE_CAMERA_KEYS = ("lookat", "distance", "azimuth", "elevation")

# Primitive tessellation used for the GL context: geometry is processed on the CPU under llvmpipe, so
# fewer triangles per capsule/cylinder roughly halve the cost of capsule-heavy scenes.
_LOW_TESSELLATION = {"numslices": 12, "numstacks": 6, "numquads": 1}

# Rendering flags that each add a pass or a full-screen effect; none is visible at 48 px.
_SLOW_RENDER_FLAGS = ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_FOG", "mjRND_HAZE")

_INSTALL_HINT = (
    "Set MUJOCO_GL=egl before mujoco is imported (import sb3_skewfit first, or export it in the shell) and "
    "install the EGL/Mesa system libraries (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri)"
)


_LIVE_RENDERERS: weakref.WeakSet[OffscreenRenderer] = weakref.WeakSet()
_CLOSE_AT_EXIT_REGISTERED = False


def _close_live_renderers() -> None:
    for renderer in list(_LIVE_RENDERERS):
        renderer.close()


class RenderingBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo's offscreen renderer."""


_GL_INHERITED_THROUGH_FORK = False


def _note_fork() -> None:
    # A child forked after the parent initialised EGL inherits a driver state whose threads did not
    # survive the fork: creating a context there hangs. Remember it, to raise instead.
    global _GL_INHERITED_THROUGH_FORK
    egl = sys.modules.get("mujoco.egl")
    if egl is not None and getattr(egl, "EGL_DISPLAY", None) is not None:
        _GL_INHERITED_THROUGH_FORK = True


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_note_fork)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _backend_error(exc: BaseException | None) -> RenderingBackendError:
    selected = os.environ.get("MUJOCO_GL", "")
    try:
        from mujoco.rendering.classic import gl_context

        imported_with = getattr(gl_context, "_MUJOCO_GL", selected)
    except Exception:  # pragma: no cover - very old or very new mujoco layouts
        imported_with = selected
    cause = "no GL context class available" if exc is None else f"{type(exc).__name__}: {_one_line(exc)}"
    note = ""
    if imported_with != selected.lower().strip():
        note = f"; mujoco was imported with MUJOCO_GL={imported_with!r}, before MUJOCO_GL={selected!r} was set"
    return RenderingBackendError(
        f"MuJoCo offscreen rendering is unavailable (MUJOCO_GL={selected!r}; {cause}{note}). {_INSTALL_HINT}."
    )


def check_gl_backend() -> str:
    """Create and free a 1 x 1 offscreen OpenGL context.

    :return: the backend in use (the value of ``MUJOCO_GL``)
    :raises RenderingBackendError: with one line naming ``MUJOCO_GL=egl`` and the system packages to
        install, if no context can be created
    """
    try:
        from mujoco.rendering.classic import gl_context
    except Exception as exc:
        raise _backend_error(exc) from exc
    context_class = getattr(gl_context, "GLContext", None)
    if context_class is None:
        raise _backend_error(None)
    try:
        context = context_class(1, 1)
        context.make_current()
        context.free()
    except Exception as exc:
        raise _backend_error(exc) from exc
    return os.environ.get("MUJOCO_GL", "")


def camera_names(model: mujoco.MjModel) -> list[str]:
    """:return: the names of the cameras defined in ``model``"""
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"<unnamed camera {i}>" for i in range(model.ncam)]


def make_camera(model: mujoco.MjModel, camera: CameraSpec = None) -> mujoco.MjvCamera:
    """Turn a camera description into an ``MjvCamera`` (validated without any GL call).

    :param model: the model the camera belongs to
    :param camera: ``None`` for MuJoCo's default free camera, a camera name or id of ``model``, or a
        dict with any of ``lookat`` (3 floats), ``distance``, ``azimuth``, ``elevation`` (degrees) for
        a free camera; missing keys keep MuJoCo's default free camera values
    :return: the camera
    :raises ValueError: for an unknown camera name or id (the message lists the model's cameras) or
        an unknown dict key
    """
    cam = mujoco.MjvCamera()
    if camera is None or isinstance(camera, Mapping):
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        mujoco.mjv_defaultFreeCamera(model, cam)
        for key, value in (camera or {}).items():
            if key not in _FREE_CAMERA_KEYS:
                raise ValueError(f"Unknown free-camera key {key!r}: expected a subset of {list(_FREE_CAMERA_KEYS)}")
            if key == "lookat":
                lookat = np.asarray(value, dtype=np.float64)
                if lookat.shape != (3,):
                    raise ValueError(f"Camera 'lookat' must be 3 floats, got {value!r}")
                cam.lookat[:] = lookat
            else:
                setattr(cam, key, float(value))
        return cam
    if isinstance(camera, str):
        camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise ValueError(f"Unknown camera {camera!r}: the model defines {camera_names(model)}")
    elif isinstance(camera, (int, np.integer)):
        camera_id = int(camera)
        if not 0 <= camera_id < model.ncam:
            raise ValueError(f"Camera id {camera_id} out of range: the model defines {camera_names(model)}")
    else:
        raise ValueError(f"camera must be None, a name, an id or a dict of {list(_FREE_CAMERA_KEYS)}, got {camera!r}")
    cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
    cam.fixedcamid = camera_id
    return cam


class OffscreenRenderer:
    """A reusable, fast RGB renderer for one MuJoCo model.

    The OpenGL context is created on the first :meth:`render` call, in the process that renders,
    and re-created if the object is used in a forked child. ``offwidth``/``offheight``,
    ``offsamples = 0`` and a low primitive tessellation are applied to ``model.vis`` only while
    the context is created, then the model's own values are restored, so other renderers of the
    same model (e.g. gymnasium's ``env.render()``) are unaffected.

    :param model: the model to render
    :param width: image width in pixels
    :param height: image height in pixels
    :param camera: see :func:`make_camera`
    :param hide_sites: hide every site (goal markers, reference frames): an ``MjvOption`` whose
        ``sitegroup`` is all zeros
    :param low_tessellation: render capsules, cylinders and spheres with fewer triangles
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        width: int = 48,
        height: int = 48,
        camera: CameraSpec = None,
        *,
        hide_sites: bool = True,
        low_tessellation: bool = True,
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"Image {name} must be a positive integer, got {value!r}")
        self.model = model
        self.width = int(width)
        self.height = int(height)
        self.camera = make_camera(model, camera)
        self.low_tessellation = low_tessellation
        self.option = mujoco.MjvOption()
        if hide_sites:
            self.option.sitegroup[:] = 0
        self._renderer: mujoco.Renderer | None = None
        self._pid: int | None = None

    def _create(self) -> mujoco.Renderer:
        if _GL_INHERITED_THROUGH_FORK:
            raise RenderingBackendError(
                "This process was forked after its parent had created an EGL context, and MuJoCo cannot render in it: "
                "create SubprocVecEnv with start_method='forkserver' (SB3's default on Linux) or 'spawn', "
                "or render nothing in the parent before forking."
            )
        vis = self.model.vis
        saved = {
            "offwidth": vis.global_.offwidth,
            "offheight": vis.global_.offheight,
            "offsamples": vis.quality.offsamples,
            **{key: getattr(vis.quality, key) for key in _LOW_TESSELLATION},
        }
        try:
            # The offscreen buffer is allocated from these values when the context is made.
            vis.global_.offwidth = self.width
            vis.global_.offheight = self.height
            vis.quality.offsamples = 0
            if self.low_tessellation:
                for key, value in _LOW_TESSELLATION.items():
                    setattr(vis.quality, key, min(value, getattr(vis.quality, key)))
            try:
                renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
            except Exception as exc:
                raise _backend_error(exc) from exc
        finally:
            vis.global_.offwidth = saved["offwidth"]
            vis.global_.offheight = saved["offheight"]
            vis.quality.offsamples = saved["offsamples"]
            for key in _LOW_TESSELLATION:
                setattr(vis.quality, key, saved[key])
        for flag in _SLOW_RENDER_FLAGS:
            renderer.scene.flags[getattr(mujoco.mjtRndFlag, flag)] = False
        global _CLOSE_AT_EXIT_REGISTERED
        if not _CLOSE_AT_EXIT_REGISTERED:
            # Registered after mujoco's own EGL clean-up, so it runs first (atexit is LIFO): contexts
            # freed after eglTerminate raise noisy errors at interpreter exit.
            atexit.register(_close_live_renderers)
            _CLOSE_AT_EXIT_REGISTERED = True
        _LIVE_RENDERERS.add(self)
        return renderer

    def render(self, data: mujoco.MjData, *, refresh: bool = True) -> np.ndarray:
        """Render the current state of ``data``.

        :param data: the simulation data to draw
        :param refresh: recompute positions first (``mj_kinematics`` + ``mj_camlight``): after
            ``mj_step`` or after writing ``qpos`` the stored body poses are stale
        :return: a new ``(height, width, 3)`` uint8 RGB array
        """
        if self._renderer is None or self._pid != os.getpid():
            # A renderer inherited through fork shares the parent's GL state: make a fresh one.
            self._renderer = self._create()
            self._pid = os.getpid()
        if refresh:
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_camlight(self.model, data)
        self._renderer.update_scene(data, camera=self.camera, scene_option=self.option)
        return self._renderer.render()

    def close(self) -> None:
        """Free the GL context (a later :meth:`render` creates a new one)."""
        if self._renderer is not None and self._pid == os.getpid():
            # mujoco's Renderer.close frees its MjrContext in whatever GL context is current, which
            # deletes another live renderer's buffers (same object ids): make ours current first.
            gl_context = getattr(self._renderer, "_gl_context", None)
            if gl_context is not None:
                gl_context.make_current()
            self._renderer.close()
        _LIVE_RENDERERS.discard(self)
        self._renderer = None
        self._pid = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
