"""pyrender's flat forward pass, replayed: the same drawing per frame without its per-frame Python.

    pyrender scene (after one pyrender render) ──DrawList.draw──▶ the same framebuffer contents

After pyrender has drawn a scene once (uploading its meshes and textures and
compiling its programs), every later frame of a preview draws the same
primitives with the same programs and state; only the camera's matrices and
the vertex data we rewrite in place change. pyrender still works everything
out from scratch each frame: the program for every primitive from its flags
and defines, a ``glGetUniformLocation`` per uniform per primitive, the node
order, the material's textures and factors, about 60 GL calls through
PyOpenGL's wrappers (each followed by a ``glGetError``). :class:`DrawList`
looks each primitive's program, uniform locations, vertex array and material
state up once, and then sets what pyrender's forward pass sets for
the ``FLAT`` flag (no lights, no shadows, no segmentation) — the same uniform
values, the same state, the same draws in the same order — skipping every
call that would set a value GL already holds (a program keeps its uniforms, a
context its state). The picture is the same bit for bit (tests draw both ways
and compare).

A list replays a scene whose set of meshes and primitives is what it was when
the list was made; visibility, the background colour, node and camera poses
may change (they are read each frame). :meth:`DrawList.matches` tells when a
new list is needed. Nothing else may change the context's drawing state
between two replays (read-backs and buffer uploads do not).

**The backdrop.** Meshes named ``static`` (the floor and the horizon) look
the same in every frame the camera does not move. They are drawn first, into
the cleared framebuffer; once two frames in a row have drawn them from the
same camera, the framebuffer's colour and depth after them are copied aside
(``glBlitFramebuffer``), and later frames from that camera start from the
copy instead of clearing and drawing them again: a copy of 1.8 MB at
480 × 480 in place of the floor's fragments, the largest part of a frame.
The figure is then drawn over it with the same depth test against the same
depths, so the picture is the one a full pass draws. pyrender itself orders
opaque meshes at the same distance as a set happens to hold them; drawing
the static ones first can differ from it only where two opaque surfaces are
at exactly the same depth, which the shadow's lift above the floor avoids.
A multisampled framebuffer draws every frame in full (a copy would have to
keep four samples a pixel).
"""

from __future__ import annotations

import ctypes

import numpy as np

from preview.render import compat

# What a uniform is set with, as pyrender's ShaderProgram.set_uniform chooses it.
_MAT4, _VEC, _FLOAT, _INT = "mat4", "vec", "float", "int"


class _Item:
    """One primitive as pyrender binds and draws it: program, uniforms, vertex array, state."""

    def __init__(self, renderer, primitive, flags):
        from OpenGL import GL
        from pyrender.constants import GLTF, ProgramFlags, TexFlags
        from pyrender.material import MetallicRoughnessMaterial, SpecularGlossinessMaterial

        self.program = pid = compat.primitive_program(renderer, primitive, flags, ProgramFlags.USE_MATERIAL)

        def location(name):
            return int(GL.glGetUniformLocation(pid, name))

        self.view, self.projection, self.eye = location("V"), location("P"), location("cam_pos")
        self.model = location("M")
        material = primitive.material
        # Textures in pyrender's binding order, each on the next texture unit, and the
        # material's factors as set_uniform converts them (1-D arrays to float32 vectors).
        self.textures, self.uniforms = [], []
        tf = material.tex_flags
        for flag, attribute, name in (
                (TexFlags.NORMAL, "normalTexture", "normal_texture"),
                (TexFlags.OCCLUSION, "occlusionTexture", "occlusion_texture"),
                (TexFlags.EMISSIVE, "emissiveTexture", "emissive_texture"),
                (TexFlags.BASE_COLOR, "baseColorTexture", "base_color_texture"),
                (TexFlags.METALLIC_ROUGHNESS, "metallicRoughnessTexture", "metallic_roughness_texture"),
                (TexFlags.DIFFUSE, "diffuseTexture", "diffuse_texture"),
                (TexFlags.SPECULAR_GLOSSINESS, "specularGlossinessTexture", "specular_glossiness_texture")):
            if tf & flag:
                texture = getattr(material, attribute)
                unit = len(self.textures)
                self.textures.append((unit, int(texture.tex_type), compat.texture_id(texture)))
                self.uniforms.append((location(f"material.{name}"), _INT, unit))
        factors = [("emissive_factor", material.emissiveFactor)]
        if isinstance(material, MetallicRoughnessMaterial):
            factors += [("base_color_factor", material.baseColorFactor), ("metallic_factor", material.metallicFactor),
                        ("roughness_factor", material.roughnessFactor)]
        elif isinstance(material, SpecularGlossinessMaterial):
            factors += [("diffuse_factor", material.diffuseFactor), ("specular_factor", material.specularFactor),
                        ("glossiness_factor", material.glossinessFactor)]
        for name, value in factors:
            if isinstance(value, np.ndarray):
                self.uniforms.append((location(f"material.{name}"), _VEC, value.astype(np.float32)))
            elif isinstance(value, float):
                self.uniforms.append((location(f"material.{name}"), _FLOAT, value))
        self.blend = (GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA) if material.alphaMode == "BLEND" else \
            (GL.GL_ONE, GL.GL_ZERO)
        self.polygon = GL.GL_LINE if material.wireframe else GL.GL_FILL
        self.cull = not material.doubleSided
        self.point_size = float(renderer.point_size) if primitive.mode == GLTF.POINTS else None
        self.vertex_array = compat.vertex_array(primitive)
        self.mode = int(primitive.mode)
        self.instances = 1 if primitive.poses is None else len(primitive.poses)
        self.count = None if primitive.indices is None else int(primitive.indices.size)
        self.vertex_count = len(primitive.positions)


class DrawList:
    """pyrender's ``FLAT | OFFSCREEN`` forward pass over one scene, with everything that cannot change
    between frames looked up once. Make it after ``renderer.render(scene, flags)`` has run once."""

    def __init__(self, renderer, scene, flags, static=()):
        self.renderer = renderer
        self.flags = flags
        primitives = [p for m in scene.meshes for p in m.primitives]
        self._primitives = frozenset(id(p) for p in primitives)
        self._items = {id(p): _Item(renderer, p, flags) for p in primitives}
        self._held: dict = {}       # what GL holds now, as this list last set it: key -> value
        self._static = frozenset(id(m) for m in static)
        self._backdrop = None       # (framebuffer, colour, depth) renderbuffers, made when first needed
        self._backdrop_key = None   # the camera and static meshes the backdrop holds
        self._last_key = None       # those of the last frame that drew the static meshes
        #: Frames started from the backdrop (read by tests and benchmarks).
        self.backdrop_frames = 0

    def matches(self, scene) -> bool:
        """Whether ``scene`` holds the primitives this list was made for, and only those."""
        return frozenset(id(p) for m in scene.meshes for p in m.primitives) == self._primitives

    def draw(self, scene) -> np.ndarray:
        """Draw ``scene`` as ``renderer.render(scene, flags)`` would and return what it returns."""
        from OpenGL import GL
        renderer = self.renderer
        # Bound every frame: a multisampled read-back binds another draw framebuffer. Viewport
        # and depth test stay as pyrender's pass set them.
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, compat.draw_framebuffer(renderer))
        V, P = compat.camera_matrices(renderer, scene)
        V, P = np.asarray(V, dtype=np.float32), np.asarray(P, dtype=np.float32)
        eye = scene.get_pose(scene.main_camera_node)[:3, 3].astype(np.float32)
        nodes = [node for node in compat.sorted_mesh_nodes(renderer, scene) if node.mesh.is_visible]
        static = [node for node in nodes if id(node.mesh) in self._static]
        moving = [node for node in nodes if id(node.mesh) not in self._static]
        key = None
        if static and compat.single_sampled(renderer):
            key = (V.tobytes(), P.tobytes(), tuple(float(c) for c in scene.bg_color),
                   tuple((id(node), np.asarray(scene.get_pose(node)).tobytes()) for node in static))
        if key is not None and key == self._backdrop_key:
            self._copy(self._backdrop[0], compat.draw_framebuffer(renderer))
            self.backdrop_frames += 1
        else:
            self._state("clear", tuple(float(c) for c in scene.bg_color), GL.glClearColor)
            GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
            self._state("multisample", (GL.GL_MULTISAMPLE,), GL.glEnable)
            self._draw_nodes(scene, static, V, P, eye)
            if key is not None and key == self._last_key:
                self._copy(compat.draw_framebuffer(renderer), self._backdrop_buffer()[0])
                self._backdrop_key = key
            if key is not None:
                self._last_key = key
        self._draw_nodes(scene, moving, V, P, eye)
        # pyrender leaves program 0 in use; so do we, so that what follows sees what it would.
        self._state("program", (0,), GL.glUseProgram)
        GL.glFlush()
        return compat.read_back(renderer, scene, self.flags)

    def _draw_nodes(self, scene, nodes, V, P, eye) -> None:
        from OpenGL import GL
        for node in nodes:
            pose = np.asarray(scene.get_pose(node), dtype=np.float32)
            for primitive in node.mesh.primitives:
                item = self._items[id(primitive)]
                program = item.program
                self._state("program", (program,), GL.glUseProgram)
                self._uniform(program, item.view, _MAT4, V)
                self._uniform(program, item.projection, _MAT4, P)
                self._uniform(program, item.eye, _VEC, eye)
                self._uniform(program, item.model, _MAT4, pose)
                for unit, target, texture in item.textures:
                    self._state(("texture", unit), (unit, target, texture), _bind_texture)
                for loc, kind, value in item.uniforms:
                    self._uniform(program, loc, kind, value)
                self._state("blend", item.blend, _blend)
                self._state("polygon", (GL.GL_FRONT_AND_BACK, item.polygon), GL.glPolygonMode)
                self._state("cull", (item.cull,), _cull)
                self._state("points", (item.point_size,), _points)
                GL.glBindVertexArray(item.vertex_array)
                if item.count is not None:
                    GL.glDrawElementsInstanced(item.mode, item.count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(0),
                                               item.instances)
                else:
                    GL.glDrawArraysInstanced(item.mode, 0, item.vertex_count, item.instances)
                GL.glBindVertexArray(0)

    def _backdrop_buffer(self):
        """The framebuffer the backdrop is kept in, made like pyrender's single-sampled one."""
        if self._backdrop is None:
            from OpenGL import GL
            width, height = compat.framebuffer_size(self.renderer)
            color, depth = GL.glGenRenderbuffers(2)
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, color)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA, width, height)
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, width, height)
            framebuffer = GL.glGenFramebuffers(1)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, framebuffer)
            GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, color)
            GL.glFramebufferRenderbuffer(GL.GL_DRAW_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, compat.draw_framebuffer(self.renderer))
            self._backdrop = (int(framebuffer), int(color), int(depth))
        return self._backdrop

    def _copy(self, source: int, target: int) -> None:
        """Colour and depth of framebuffer ``source`` into ``target``, pixel for pixel; leaves the
        main framebuffer bound for drawing."""
        from OpenGL import GL
        width, height = compat.framebuffer_size(self.renderer)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, source)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, target)
        GL.glBlitFramebuffer(0, 0, width, height, 0, 0, width, height,
                             GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT, GL.GL_NEAREST)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, compat.draw_framebuffer(self.renderer))

    def delete(self) -> None:
        """Free the backdrop's framebuffer (the context must be current)."""
        if self._backdrop is not None:
            from OpenGL import GL
            framebuffer, color, depth = self._backdrop
            GL.glDeleteFramebuffers(1, [framebuffer])
            GL.glDeleteRenderbuffers(2, [color, depth])
            self._backdrop = self._backdrop_key = None

    def _state(self, key, value: tuple, function) -> None:
        """``function(*value)`` unless the last call for ``key`` set the same ``value``."""
        if self._held.get(key) != value:
            function(*value)
            self._held[key] = value

    def _uniform(self, program: int, loc: int, kind: str, value) -> None:
        """Set uniform ``loc`` of ``program`` (bound) unless it holds ``value`` already; -1 (a name
        the program lacks) is skipped, as pyrender's set_uniform skips it."""
        if loc == -1:
            return
        from OpenGL import GL
        held = value.tobytes() if isinstance(value, np.ndarray) else value
        key = (program, loc)
        if self._held.get(key) == held:
            return
        if kind == _MAT4:
            GL.glUniformMatrix4fv(loc, 1, GL.GL_TRUE, value)
        elif kind == _VEC:
            (GL.glUniform1fv, GL.glUniform2fv, GL.glUniform3fv, GL.glUniform4fv)[value.shape[0] - 1](loc, 1, value)
        elif kind == _FLOAT:
            GL.glUniform1f(loc, value)
        else:
            GL.glUniform1i(loc, value)
        self._held[key] = held


def _bind_texture(unit: int, target: int, texture: int) -> None:
    from OpenGL import GL
    GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
    GL.glBindTexture(target, texture)


def _blend(source: int, destination: int) -> None:
    from OpenGL import GL
    GL.glEnable(GL.GL_BLEND)
    GL.glBlendFunc(source, destination)


def _cull(cull: bool) -> None:
    from OpenGL import GL
    if cull:
        GL.glEnable(GL.GL_CULL_FACE)
        GL.glCullFace(GL.GL_BACK)
    else:
        GL.glDisable(GL.GL_CULL_FACE)


def _points(size: float | None) -> None:
    from OpenGL import GL
    if size is None:
        GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
    else:
        GL.glEnable(GL.GL_PROGRAM_POINT_SIZE)
        GL.glPointSize(size)
