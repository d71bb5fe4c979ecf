"""The benchmark's baseline: the straightforward renderer, one pyrender scene node per joint and per bone.

    world positions (F, B, 3) ──NodeRenderer.render(frame)──▶ pixels (H, W, 3) uint8

Kept out of the package: nothing in ``preview`` draws with it. ``bench/run.py``,
``bench/baseline.py`` and ``bench/render_only.py`` measure the fast renderer
against it, and a test cross-checks the two renderers' pictures.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from preview.render import compat  # noqa: E402
from preview.render.base import Floor, _material  # noqa: E402
from preview.render.platform import gl_failure  # noqa: E402
from preview.render.stick import FigureRenderer  # noqa: E402
from preview.view.figure import BONE_WIDTH_OF_RADIUS, bone_template, bone_transforms, sphere_template  # noqa: E402
from preview.view.plan import ground_gain, to_linear  # noqa: E402


class NodeRenderer(FigureRenderer):
    """The straightforward renderer, for comparison: one scene node per joint and per bone.

    Same camera, light, colours and ground as :class:`FigureRenderer` (no
    shadow), drawn the way pyrender is usually driven: every frame sets every
    node's pose, pyrender lights each pixel with its PBR shader and draws each
    node on its own, and ``pyrender.OffscreenRenderer.render`` reads back
    colour and depth. Arguments as for :class:`FigureRenderer`, whose view it draws under
    (its own layers and frame loop stand aside: :meth:`render` does it all).
    """

    def _start(self):
        view = self.view
        try:
            self._offscreen = self._pyrender.OffscreenRenderer(view.width, view.height)
        except Exception as exc:  # noqa: BLE001
            raise gl_failure(self.options.backend, exc) from None
        self._gl_renderer = self._offscreen._renderer
        # pyrender's OffscreenRenderer is not our GLContext, which mends the shader cache for ours:
        # without the mend (PyOpenGL 3.1.x under OSMesa) every frame compiles and keeps a program per
        # node, 120 of them, about 360 MB a frame at 480 x 480; a benchmark process grew to 23 GB.
        compat.mend_shader_cache(self._pyrender)      # its context is current now
        self._programs = None

    def _stop(self):
        self._offscreen.delete()

    def _layers(self):
        pyrender, view = self._pyrender, self.view
        linear = to_linear(self.colors)

        def mesh(template, rgb):
            vertices, normals, faces = template
            rgba = np.tile(np.append(rgb, 1.0), (len(vertices), 1))
            return pyrender.Mesh([pyrender.Primitive(positions=vertices, normals=normals, color_0=rgba,
                                                     indices=faces, material=_material(pyrender))])

        sphere, bone = sphere_template(view.sphere_subdivisions), bone_template()
        self._bones = np.flatnonzero(self.parents >= 0)
        self._joint_nodes = [self.scene.add(mesh(sphere, linear[b])) for b in range(len(self.parents))]
        self._bone_nodes = [self.scene.add(mesh(bone, linear[b])) for b in self._bones]
        self._width = BONE_WIDTH_OF_RADIUS * view.radii[self._bones]
        self._roll_reference = -view.poses[0, :3, 2]
        # The floor undoes the lighting, so that it shows its colours.
        return [Floor(pyrender, self.scene, view, 1.0 / ground_gain(view), linear=True)]

    def render(self, frame: int) -> np.ndarray:
        """Picture of frame ``frame``: (H, W, 3) uint8, top row first."""
        frame = self._check_frame(frame)
        p = self.positions[frame]
        head = p[self.parents[self._bones]]
        transform, _ = bone_transforms(head, p[self._bones], self._width, self._roll_reference)
        for b, node in enumerate(self._joint_nodes):
            pose = np.eye(4)
            pose[:3, :3] *= self.view.radii[b]
            pose[:3, 3] = p[b]
            self.scene.set_pose(node, pose)
        for k, node in enumerate(self._bone_nodes):
            pose = np.eye(4)
            pose[:3, :3] = transform[k]      # the shader derives normals from the whole matrix
            pose[:3, 3] = head[k]
            self.scene.set_pose(node, pose)
        self._place_camera(frame)
        color, _depth = self._offscreen.render(self.scene)
        # Compiled in the first frame (made by __init__), never again: a count that grows means the
        # cache misses and memory grows by hundreds of MB a frame; stop before the machine does.
        programs = compat.program_count(self._gl_renderer)
        if self._programs is None:
            self._programs = programs
        elif programs != self._programs:
            raise RuntimeError(f"NodeRenderer: pyrender compiled {programs - self._programs} more GL programs "
                               "after the first frame (its shader cache misses; see compat.mend_shader_cache)")
        return np.ascontiguousarray(color)
