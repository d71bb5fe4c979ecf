"""pyrender's flat forward pass, replayed: the same GL calls per frame without its per-frame Python.

    pyrender scene (after one pyrender render) ──DrawList.draw──▶ the same framebuffer contents

After pyrender has drawn a scene once (uploading its meshes and textures and
compiling its programs), every later frame of a preview makes the same GL
calls with the same arguments, except the camera's matrices and the vertex
data we rewrite in place. pyrender still works them out from scratch each
frame: the program for every primitive from its flags and defines, a
``glGetUniformLocation`` per uniform per primitive, the node order, the
material's textures and factors; at 480 × 480 that is about half of what the
stick figure costs a frame on top of llvmpipe's own drawing (measured in
``docs/picture.md``). :class:`DrawList` looks each primitive's program,
uniform locations, vertex array and material state up once and then issues
what ``pyrender.Renderer._forward_pass`` issues for the ``FLAT`` flag (no
lights, no shadows, no segmentation): the same uniforms with the same values,
the same state, the same draws in the same order. The picture is the same
bit for bit (a test draws both ways and compares).

It replays a scene whose set of meshes and primitives is what it was when the
list was made; visibility, the background colour, node and camera poses may
change (they are read each frame). A renderer that changes more makes a new
list (:meth:`DrawList.matches`).
"""

from __future__ import annotations

import ctypes

import numpy as np


class _Item:
    """One primitive as pyrender binds and draws it: program, uniform locations, vertex array, state."""

    def __init__(self, renderer, primitive, flags):
        from OpenGL import GL
        from pyrender.constants import GLTF, ProgramFlags, TexFlags
        from pyrender.material import MetallicRoughnessMaterial, SpecularGlossinessMaterial

        program = renderer._get_primitive_program(primitive, flags, ProgramFlags.USE_MATERIAL)
        self.program = int(program._program_id)
        pid = self.program

        def location(name):
            return int(GL.glGetUniformLocation(pid, name))

        self.camera = (location("V"), location("P"), location("cam_pos"))
        self.model = location("M")
        material = primitive.material
        # Textures in pyrender's binding order: each gets the next texture unit.
        textures = []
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
                textures.append((len(textures), texture.tex_type, int(texture._texid), location(f"material.{name}")))
        self.textures = textures
        # The material's factors, as set_uniform converts them (1-D arrays to float32 vectors).
        factors = [("emissive_factor", material.emissiveFactor)]
        if isinstance(material, MetallicRoughnessMaterial):
            factors += [("base_color_factor", material.baseColorFactor), ("metallic_factor", material.metallicFactor),
                        ("roughness_factor", material.roughnessFactor)]
        elif isinstance(material, SpecularGlossinessMaterial):
            factors += [("diffuse_factor", material.diffuseFactor), ("specular_factor", material.specularFactor),
                        ("glossiness_factor", material.glossinessFactor)]
        self.factors = []
        for name, value in factors:
            loc = location(f"material.{name}")
            if loc == -1:          # not in this program: pyrender's set_uniform skips it too
                continue
            if isinstance(value, np.ndarray):
                self.factors.append((_VECTOR[value.shape[0]], loc, value.astype(np.float32)))
            elif isinstance(value, float):
                self.factors.append((GL.glUniform1f, loc, value))
        self.blend = (GL.GL_SRC_ALPHA, GL.GL_ONE_MINUS_SRC_ALPHA) if material.alphaMode == "BLEND" else \
            (GL.GL_ONE, GL.GL_ZERO)
        self.wireframe = bool(material.wireframe)
        self.cull = not material.doubleSided
        self.points = primitive.mode == GLTF.POINTS
        self.vertex_array = int(primitive._vaid)
        self.mode = int(primitive.mode)
        self.instances = 1 if primitive.poses is None else len(primitive.poses)
        self.count = None if primitive.indices is None else int(primitive.indices.size)
        self.vertex_count = len(primitive.positions)


def _matrix(loc, value):
    from OpenGL import GL
    if loc != -1:
        GL.glUniformMatrix4fv(loc, 1, GL.GL_TRUE, np.asarray(value, dtype=np.float32))


_VECTOR: dict = {}


class DrawList:
    """pyrender's ``FLAT | OFFSCREEN`` forward pass over one scene, with everything that cannot change
    between frames looked up once. Make it after ``renderer.render(scene, flags)`` has run once."""

    def __init__(self, renderer, scene, flags):
        from OpenGL import GL
        if not _VECTOR:
            _VECTOR.update({1: GL.glUniform1fv, 2: GL.glUniform2fv, 3: GL.glUniform3fv, 4: GL.glUniform4fv})
        self.renderer = renderer
        self.flags = flags
        self._primitives = frozenset(id(p) for m in scene.meshes for p in m.primitives)
        self._items = {id(p): _Item(renderer, p, flags) for m in scene.meshes for p in m.primitives}

    def matches(self, scene) -> bool:
        """Whether ``scene`` holds the primitives this list was made for, and only those."""
        return frozenset(id(p) for m in scene.meshes for p in m.primitives) == self._primitives

    def draw(self, scene) -> np.ndarray:
        """Draw ``scene`` as ``renderer.render(scene, flags)`` would and return what it returns."""
        from OpenGL import GL
        renderer, flags = self.renderer, self.flags
        renderer._configure_forward_pass_viewport(flags)
        GL.glClearColor(*scene.bg_color)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_DEPTH_BUFFER_BIT)
        GL.glEnable(GL.GL_MULTISAMPLE)
        V, P = renderer._get_camera_matrices(scene)
        cam_pos = scene.get_pose(scene.main_camera_node)[:3, 3].astype(np.float32)
        V, P = np.asarray(V, dtype=np.float32), np.asarray(P, dtype=np.float32)
        used = False
        for node in renderer._sorted_mesh_nodes(scene):
            mesh = node.mesh
            if not mesh.is_visible:
                continue
            pose = None
            for primitive in mesh.primitives:
                item = self._items[id(primitive)]
                GL.glUseProgram(item.program)
                used = True
                view, projection, eye = item.camera
                _matrix(view, V)
                _matrix(projection, P)
                if eye != -1:
                    GL.glUniform3fv(eye, 1, cam_pos)
                if pose is None:
                    pose = np.asarray(scene.get_pose(node), dtype=np.float32)
                _matrix(item.model, pose)
                GL.glBindVertexArray(item.vertex_array)
                for unit, target, texture, loc in item.textures:
                    GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
                    GL.glBindTexture(target, texture)
                    if loc != -1:
                        GL.glUniform1i(loc, unit)
                for function, loc, value in item.factors:
                    if function is GL.glUniform1f:
                        function(loc, value)
                    else:
                        function(loc, 1, value)
                GL.glEnable(GL.GL_BLEND)
                GL.glBlendFunc(*item.blend)
                GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_LINE if item.wireframe else GL.GL_FILL)
                if item.cull:
                    GL.glEnable(GL.GL_CULL_FACE)
                    GL.glCullFace(GL.GL_BACK)
                else:
                    GL.glDisable(GL.GL_CULL_FACE)
                GL.glDisable(GL.GL_PROGRAM_POINT_SIZE)
                if item.points:
                    GL.glEnable(GL.GL_PROGRAM_POINT_SIZE)
                    GL.glPointSize(renderer.point_size)
                if item.count is not None:
                    GL.glDrawElementsInstanced(item.mode, item.count, GL.GL_UNSIGNED_INT, ctypes.c_void_p(0),
                                               item.instances)
                else:
                    GL.glDrawArraysInstanced(item.mode, 0, item.vertex_count, item.instances)
                GL.glBindVertexArray(0)
        if used:
            GL.glUseProgram(0)
        GL.glFlush()
        return renderer._read_main_framebuffer(scene, flags)
