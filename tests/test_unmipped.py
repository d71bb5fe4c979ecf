"""The floor's texture is uploaded without mipmaps (a linear sampler never reads them): the same
pictures as pyrender's mipmapped upload, without the mipmap levels."""

import numpy as np
import pytest

from preview.render import base as render_base
from preview.render.compat import texture_id, unmipped_texture
from preview.render.stick import FigureRenderer
from preview.view.options import RenderOptions
from support.synthetic import walker


def floor_texture(renderer):
    mesh = renderer._static_meshes[0]
    return next(p.material.baseColorTexture for p in mesh.primitives if p.material.baseColorTexture is not None)


def test_the_floor_has_no_mipmaps_and_draws_the_same(monkeypatch):
    positions, parents, colors = walker(6, 21)
    options = RenderOptions(size=(96, 80), follow=False, elevation=40)
    with FigureRenderer(positions, parents, colors, options=options) as plain:
        from OpenGL import GL  # after the renderer has chosen PyOpenGL's platform

        texture = floor_texture(plain)
        GL.glBindTexture(GL.GL_TEXTURE_2D, texture_id(texture))
        assert GL.glGetTexLevelParameteriv(GL.GL_TEXTURE_2D, 0, GL.GL_TEXTURE_WIDTH) > 1
        assert GL.glGetTexLevelParameteriv(GL.GL_TEXTURE_2D, 1, GL.GL_TEXTURE_WIDTH) == 0    # no level 1
        unmipped = [plain.render(i) for i in range(6)]
    monkeypatch.setattr(render_base, "unmipped_texture", lambda pyrender, **kw: pyrender.Texture(**kw))
    with FigureRenderer(positions, parents, colors, options=options) as mipped:
        GL.glBindTexture(GL.GL_TEXTURE_2D, texture_id(floor_texture(mipped)))
        assert GL.glGetTexLevelParameteriv(GL.GL_TEXTURE_2D, 1, GL.GL_TEXTURE_WIDTH) > 0       # pyrender's own
        for i, picture in enumerate(unmipped):
            assert np.array_equal(picture, mipped.render(i)), i


def test_a_sampler_that_reads_mipmaps_is_refused():
    pyrender = render_base.load_pyrender("osmesa")
    from OpenGL import GL

    sampler = pyrender.Sampler(magFilter=GL.GL_LINEAR, minFilter=GL.GL_LINEAR_MIPMAP_LINEAR)
    with pytest.raises(ValueError, match="reads no mipmaps"):
        unmipped_texture(pyrender, source=np.zeros((4, 4, 3), np.uint8), source_channels="RGB", sampler=sampler)
