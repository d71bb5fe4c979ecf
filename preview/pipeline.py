"""The whole pipeline in a few calls, for the CLI and for library users.

    positions = pose_motion(motion, skeleton, times)          # (F, B, 3) metres
    for frame in render_motion(motion, skeleton, times):      # (H, W, 3) uint8
        ...

Only :func:`render_motion` touches GL (through :mod:`preview.render`).
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator

import numpy as np

from .mot import Motion
from .pose import joint_positions, local_matrices, pose_channels, world_matrices
from .sample import Channels, sample_channels


def _stderr(message: str) -> None:
    print(f"mot-preview: warning: {message}", file=sys.stderr)


def pose_motion(motion: Motion, skeleton, times=None, *, channels: Channels | None = None,
                warn: Callable[[str], None] | None = _stderr) -> np.ndarray:
    """World joint positions (F, B, 3) of ``skeleton`` posed by ``motion`` at frames ``times``.

    ``times``: motion frames (F,), fractions allowed; default every frame once.
    Curves for bones the skeleton lacks are reported once through ``warn``
    and ignored.
    """
    if channels is None:
        channels = sample_channels(motion, times)
    pose, missing = pose_channels(skeleton, channels.keys, channels.values)
    if missing and warn:
        warn(f"the skeleton has no bone with .mot index {', '.join(map(str, missing))}; "
             f"curves for {'it' if len(missing) == 1 else 'them'} are ignored")
    non_finite = ~np.isfinite(channels.values)
    if non_finite.any() and warn:
        warn(f"{int(non_finite.sum())} sampled values are NaN or infinite; the rest pose is used there")
    return joint_positions(world_matrices(local_matrices(pose), skeleton.parents))


def render_positions(positions: np.ndarray, skeleton, options=None) -> Iterator[np.ndarray]:
    """Render precomputed joint positions (F, B, 3) frame by frame as (H, W, 3) uint8."""
    from .render import FigureRenderer, RenderOptions

    with FigureRenderer(positions, skeleton.parents, skeleton.colors, skeleton.radii,
                        options or RenderOptions()) as renderer:
        yield from renderer.frames()


def render_motion(motion: Motion, skeleton, times=None, options=None) -> Iterator[np.ndarray]:
    """Pose and render: one (H, W, 3) uint8 picture per entry of ``times``."""
    yield from render_positions(pose_motion(motion, skeleton, times), skeleton, options)
