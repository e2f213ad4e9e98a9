"""Offscreen RGB and depth images from the scene's two cameras (seed 002's two RealSenses).

``MUJOCO_GL`` is set to ``egl`` by ``graspdata`` before MuJoCo is imported, so this
works headless. One GL context per compiled model serves all its trials (creating a
context costs far more than a frame). Each view is rendered twice, for RGB (4×
multisampled) and for depth (at pixel centres); shadows are off, which cuts a
software-rendered frame from about 60 ms to about 5 ms on this project's machine.

Depth is stored like a RealSense stream: uint16 millimetres along the camera axis, 0
where nothing was hit (the background at the far plane).
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspdata.closing import Closing
from graspdata.rendering import explain_gl_errors
from graspdata.tactile.scene import SHOWN_GEOM_GROUPS, TactileScene

NO_DEPTH = 0
_MAX_DEPTH_MM = np.iinfo(np.uint16).max
_FAR_FRACTION = 0.999  # depths this close to the far plane are background


class Cameras(Closing):
    """Renders every view of a ``TactileScene``; use as a context manager or ``close()``."""

    def __init__(self, scene: TactileScene) -> None:
        model = scene.model
        width_px, height_px = scene.image_size_px
        self._scene = scene
        with explain_gl_errors():
            self._gl = mujoco.GLContext(width_px, height_px)
            self._gl.make_current()
            self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        # Read depth as reversed Z (0 at the far plane), the convention ``_depth_mm`` inverts
        # and the one ``mujoco.Renderer`` uses.
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._view = mujoco.MjvScene(model, maxgeom=1000)
        self._view.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self._view.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = 0
        self._option.geomgroup[list(SHOWN_GEOM_GROUPS)] = 1
        self._option.sitegroup[:] = 0
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._perturb = mujoco.MjvPerturb()
        self._rect = mujoco.MjrRect(0, 0, width_px, height_px)
        self._rgb = np.zeros((height_px, width_px, 3), dtype=np.uint8)
        self._zbuffer = np.zeros((height_px, width_px), dtype=np.float32)
        extent = model.stat.extent
        self._near_m = model.vis.map.znear * extent
        self._far_m = model.vis.map.zfar * extent

    def capture(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(RGB ``(views, H, W, 3)`` uint8, depth ``(views, H, W)`` uint16 mm) of ``data``."""
        self._gl.make_current()
        rgbs, depths = [], []
        for camera_id in self._scene.camera_ids:
            self._camera.fixedcamid = camera_id
            mujoco.mjv_updateScene(
                self._scene.model,
                data,
                self._option,
                self._perturb,
                self._camera,
                mujoco.mjtCatBit.mjCAT_ALL,
                self._view,
            )
            mujoco.mjr_render(self._rect, self._view, self._context)
            mujoco.mjr_readPixels(self._rgb, None, self._rect, self._context)
            # Depth from a second, segmentation-mode pass: it renders without multisampling,
            # so each pixel's depth is at its centre (a multisampled buffer resolves depth
            # at a sample position, off by up to 3 % at the table's grazing angle).
            self._view.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
            self._view.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
            mujoco.mjr_render(self._rect, self._view, self._context)
            mujoco.mjr_readPixels(None, self._zbuffer, self._rect, self._context)
            self._view.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 0
            self._view.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 0
            rgbs.append(np.flipud(self._rgb).copy())  # OpenGL rows run bottom-up
            depths.append(self._depth_mm(np.flipud(self._zbuffer)))
        return np.stack(rgbs), np.stack(depths)

    def _depth_mm(self, zbuffer: np.ndarray) -> np.ndarray:
        """Metric depth (mm) from MuJoCo's reversed-Z buffer (1 at the near plane, 0 at the far).

        The perspective mapping inverted in float64, as ``mujoco.Renderer`` does.
        """
        near, far = self._near_m, self._far_m
        depth_m = far * near / (zbuffer.astype(np.float64) * (far - near) + near)
        missing = depth_m >= _FAR_FRACTION * far
        depth_mm = np.clip(np.rint(depth_m * 1000.0), 0, _MAX_DEPTH_MM)
        return np.where(missing, NO_DEPTH, depth_mm).astype(np.uint16)

    def close(self) -> None:
        self._context.free()
        self._gl.free()
