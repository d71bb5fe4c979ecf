"""Whether the default camera follows the figure, said once.

    world positions (F, B, 3) or their FigureSummary, RenderOptions(follow=None)
          ──decide_follow──▶ RenderOptions(follow=True|False)

Pure: the decision is :func:`preview.view.camera.should_follow` (the root travels
farther than the figure's own extent over the frames shown); this module
only resolves the option and words the one line a user sees, so the CLI and
library callers say the same thing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from preview.view.camera import travel_and_extent


def decide_follow(positions, options, *, say: Callable[[str], None] | None = None):
    """``options`` with ``follow`` decided: as given if True or False, else by the motion.

    ``positions``: (F, B, 3), the drawn joints (``options.root`` indexes them),
    or their :class:`~preview.view.summary.FigureSummary` made for ``options``
    (whose proxy stands in for them, the root first). When the camera is made
    to follow by this decision, ``say`` gets one line saying so and how to
    turn it off (a notice, not a warning: nothing is wrong).
    """
    summary = hasattr(positions, "proxy")
    joints, frames = (positions.joint_count, positions.frame_count) if summary else positions.shape[:2]
    if options.follow is not None or not 0 <= options.root < joints or frames == 0:
        return options
    travel, extent = travel_and_extent(positions.proxy(), 0) if summary else travel_and_extent(positions,
                                                                                                options.root)
    follow = travel > extent
    if follow and say:
        say(f"the figure travels {travel:.3g} units, farther than its own extent ({extent:.3g}): "
             f"the camera follows it (--no-follow for a fixed camera)")
    return dataclasses.replace(options, follow=follow)
