"""A motion's pictures in one call, for tests.

    a Figure, or world positions (F, B, 3) ──render_frames──▶ pictures (H, W, 3) uint8, one per frame
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from preview.render.stick import FigureRenderer
from preview.view.options import RenderOptions


def render_frames(positions, parents=None, colors=None, radii=None, options: RenderOptions | None = None,
                  indices: Iterable[int] | None = None) -> Iterator[np.ndarray]:
    """Pictures (H, W, 3) uint8 of a motion, one per frame (or per index in ``indices``).

    A generator over one :class:`FigureRenderer`, closed when the generator is
    exhausted or closed. Arguments as for :class:`FigureRenderer`.
    """
    with FigureRenderer(positions, parents, colors, radii, options) as renderer:
        yield from renderer.frames(indices)
