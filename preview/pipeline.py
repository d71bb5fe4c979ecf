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


def motion_pose(motion: Motion, skeleton, times=None, *, channels: Channels | None = None,
                warn: Callable[[str], None] | None = _stderr) -> tuple[np.ndarray, Channels]:
    """Every bone's nine channels at frames ``times``: ``(pose (F, B, 9) float64, channels)``.

    ``pose`` is the skeleton's rest pose with each sampled curve replacing its
    channel (:func:`preview.pose.pose_channels`): translation in model units,
    Euler XYZ rotation in radians, scale factors. ``channels`` are the sampled
    curves it was made from. ``times``: motion frames (F,), fractions
    allowed; default every frame once. Curves for bones the skeleton lacks,
    and non-finite samples, are reported once through ``warn``.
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
    return pose, channels


def pose_motion(motion: Motion, skeleton, times=None, *, channels: Channels | None = None,
                warn: Callable[[str], None] | None = _stderr) -> np.ndarray:
    """World joint positions (F, B, 3) of ``skeleton`` posed by ``motion`` at frames ``times``.

    ``times``: motion frames (F,), fractions allowed; default every frame once.
    Curves for bones the skeleton lacks are reported once through ``warn``
    and ignored.
    """
    pose, _ = motion_pose(motion, skeleton, times, channels=channels, warn=warn)
    return joint_positions(world_matrices(local_matrices(pose), skeleton.parents))


def drawn_figure(positions: np.ndarray, skeleton):
    """What the stick figure shows: (positions (F, D, 3), parents (D,), colors (D, 3), radii (D,)).

    Bones marked ``"draw": false`` are left out; a drawn bone whose parent is
    left out starts a new chain (no segment to it).
    """
    keep = np.flatnonzero(skeleton.drawn)
    new = np.full(len(skeleton.names), -1, dtype=np.int64)
    new[keep] = np.arange(len(keep))
    parents = skeleton.parents[keep]
    parents = np.where(parents >= 0, new[np.maximum(parents, 0)], -1)
    return positions[:, keep], parents, skeleton.colors[keep], skeleton.radii[keep]


def figure_renderer(positions: np.ndarray, skeleton, options=None):
    """A :class:`~preview.render.FigureRenderer` for a posed skeleton (a context manager)."""
    from .render import FigureRenderer, RenderOptions

    return FigureRenderer(*drawn_figure(positions, skeleton), options or RenderOptions())


def render_positions(positions: np.ndarray, skeleton, options=None) -> Iterator[np.ndarray]:
    """Render precomputed joint positions (F, B, 3) frame by frame as (H, W, 3) uint8."""
    with figure_renderer(positions, skeleton, options) as renderer:
        yield from renderer.frames()


def render_motion(motion: Motion, skeleton, times=None, options=None) -> Iterator[np.ndarray]:
    """Pose and render: one (H, W, 3) uint8 picture per entry of ``times``."""
    yield from render_positions(pose_motion(motion, skeleton, times), skeleton, options)
