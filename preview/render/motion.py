"""The whole pipeline in a few calls, for the CLI and for library users.

    positions = pose_motion(motion, skeleton, times)          # (F, B, 3) metres
    for frame in render_motion(motion, skeleton, times):      # (H, W, 3) uint8
        ...
    for frame in render_model_motion(motion, model, times):   # a game model's mesh, skinned
        ...

    posed = PosedMotion(motion, skeleton, times)             # joints made a chunk of frames at a time
    with figure_renderer(posed, skeleton, options) as r:       # checked and planned in one first pass
        ...

Only :func:`render_motion` and :func:`render_model_motion` touch GL (through
:mod:`preview.render.stick` and :mod:`preview.render.mesh`). A stick-figure render
never holds the motion's (F, B, 3) joints: :class:`PosedMotion` poses a chunk
of frames when asked, :func:`checked_poses` checks and reports the pose as
:func:`pose_motion` does in the first pass, and the view is planned from the
per-frame reductions of that pass (:mod:`preview.view.summary`). Posing itself
(:class:`PosedMotion`, :func:`checked_poses`, :func:`pose_motion` and their
checks) lives in :mod:`preview.posing.posed`; its names are importable from here too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from preview.log import warn as log_warn
from preview.mot.motion import Motion
from preview.posing.pose import Pose
from preview.posing.posed import PosedMotion, check_pose_size, check_skin_size, checked_poses
from preview.posing.sample import Channels

if TYPE_CHECKING:                       # figure imports trimesh: only where a figure is made
    from preview.view.figure import Figure


def _drawn_bones(skeleton):
    """``(kept bone indices (D,), parents (D,), colors (D, 3), radii (D,) world units)`` of the drawn bones."""
    from preview.errors import SkeletonError

    keep = np.flatnonzero(skeleton.drawn)
    if len(keep) == 0:
        raise SkeletonError('every bone has "draw": false; there is nothing to draw', path="$.bones")
    new = np.full(len(skeleton.names), -1, dtype=np.int64)
    new[keep] = np.arange(len(keep))
    parents = skeleton.parents[keep]
    parents = np.where(parents >= 0, new[np.maximum(parents, 0)], -1)
    # Radius hints are in model units; the picture is in world units.
    scale = abs(float(np.linalg.det(skeleton.world_placement[:3, :3]))) ** (1 / 3)
    radii = np.array(skeleton.radii[keep], dtype=np.float64) * scale
    return keep, parents, skeleton.colors[keep], radii


def _capped_radii(radii: np.ndarray, largest: float, names, warn: Callable[[str], None] | None) -> np.ndarray:
    """``radii`` with those larger than the whole figure (``largest``, its size) drawn at its size."""
    too_big = np.isfinite(radii) & (radii > largest)
    if too_big.any():
        b = int(np.flatnonzero(too_big)[0])
        if warn:
            warn(f"radius {radii[b]:g} of {names[b]!r}"
                 + (f" and {int(too_big.sum()) - 1} more" if too_big.sum() > 1 else "")
                 + f" is larger than the whole figure ({largest:.3g} units); drawn at {largest:.3g}")
        radii = radii.copy()
        radii[too_big] = largest
    return radii


def drawn_figure(positions: np.ndarray, skeleton, warn: Callable[[str], None] | None = None) -> Figure:
    """What the stick figure shows: a :class:`~preview.view.figure.Figure` (positions (F, D, 3), parents (D,),
    colors (D, 3), radii (D,)), which unpacks as those four.

    Bones marked ``"draw": false`` are left out; a drawn bone whose parent is
    left out starts a new chain (no segment to it). A skeleton that draws no
    bone at all raises :class:`~preview.errors.SkeletonError`. A ``radius``
    larger than the whole figure would hide it (and a huge one leave the
    picture blank): it is drawn at the figure's size, with a warning.
    """
    from preview.view.figure import Figure, figure_size

    keep, parents, colors, radii = _drawn_bones(skeleton)
    shown = positions[:, keep]
    names = [skeleton.names[k] for k in keep]
    return Figure(shown, parents, colors, _capped_radii(radii, figure_size(shown), names, warn))


def figure_renderer(positions, skeleton, options=None, *, warn: Callable[[str], None] | None = log_warn,
                    source: str | None = None, pin: dict | None = None, info: Callable[[str], None] | None = None):
    """A :class:`~preview.render.stick.FigureRenderer` for a posed skeleton (a context manager).

    ``positions``: the world joints (F, B, 3) of :func:`pose_motion`, or a
    :class:`PosedMotion`, which is then posed a chunk at a time: once to
    check and report it as :func:`pose_motion` does (``warn``, ``source``)
    and to plan the view from per-frame reductions, then again frame by frame
    as the renderer draws, so memory stays flat in the frame count.

    With ``options.follow`` None (the default) the camera follows a motion
    whose root travels farther than the figure's extent; ``warn`` is told so
    once (:func:`preview.view.follow.decide_follow`) through ``info`` (default: the library's
    :func:`preview.log.info`), and ``warn`` of radii too large to draw. ``pin``: a view recorded
    before (:func:`preview.view.plan.view_record`, a golden set's) to draw under instead of the
    fitted one, which stays the renderer's ``fitted_view``.
    """
    from preview.render.stick import FigureRenderer
    from preview.view.figure import Figure, figure_size
    from preview.view.follow import decide_follow
    from preview.view.options import RenderOptions
    from preview.view.plan import view_summary

    options = options or RenderOptions()
    keep, parents, colors, radii = _drawn_bones(skeleton)
    if isinstance(positions, PosedMotion):
        check_pose_size(positions.frame_count, len(skeleton.names), source)
        shown, chunks = positions.drawn(keep), ((first, joints[:, keep]) for first, _, joints in
                                                checked_poses(positions, warn=warn, source=source))
    else:
        shown, chunks = np.asarray(positions)[:, keep], None
    figure = Figure(shown, parents, colors, radii)
    summary = view_summary(figure, options, chunks)                  # the one pass over the whole motion
    figure = figure._replace(radii=_capped_radii(radii, figure_size(summary.proxy()),
                                                 [skeleton.names[k] for k in keep], warn))
    return FigureRenderer(figure, options=decide_follow(summary, options, say=_info(info, warn)), summary=summary,
                          pin=pin)


def render_positions(positions, skeleton, options=None, *, warn: Callable[[str], None] | None = log_warn,
                     source: str | None = None) -> Iterator[np.ndarray]:
    """Render joint positions (F, B, 3), or a :class:`PosedMotion`, frame by frame as (H, W, 3) uint8."""
    with figure_renderer(positions, skeleton, options, warn=warn, source=source) as renderer:
        yield from renderer.frames()


def render_motion(motion: Motion, skeleton, times=None, options=None, *,
                  warn: Callable[[str], None] | None = log_warn, source: str | None = None) -> Iterator[np.ndarray]:
    """Pose and render: one (H, W, 3) uint8 picture per entry of ``times``.

    Posed a chunk of frames at a time (:class:`PosedMotion`), so memory does
    not grow with the motion. ``warn`` and ``source`` as for :func:`pose_motion`.
    """
    yield from render_positions(PosedMotion(motion, skeleton, times), skeleton, options, warn=warn, source=source)


# --------------------------------------------------------------------------- skinned models


def model_skin(model, *, warn: Callable[[str], None] | None = log_warn, source: str | None = None):
    """A model's meshes joined into one :class:`~preview.posing.skin.Skin`; unweighted vertices reported to ``warn``.

    Raises :class:`~preview.errors.ModelFormatError` naming ``source`` when
    there is nothing to draw or a vertex is bound to a joint the skeleton lacks.
    """
    from preview.errors import ModelFormatError
    from preview.posing.skin import Skin

    try:
        skin = Skin.from_meshes(model.meshes, len(model.skeleton))
    except ValueError as exc:
        raise ModelFormatError(str(exc), file=source) from None
    if skin.vertex_count == 0 or len(skin.triangles) == 0:
        raise ModelFormatError("the model has no triangles to draw; --skeleton draws its bones as a stick figure",
                               file=source)
    if skin.unweighted and warn:
        warn(f"{skin.unweighted} of {skin.vertex_count} vertices carry no bone weight; they stay at rest, as "
             "Blender leaves them")
    return skin


def pose_model(motion: Motion, model, times=None, *, skeleton=None, channels: Channels | None = None,
               warn: Callable[[str], None] | None = log_warn, source: str | None = None):
    """A model posed by ``motion``: ``(skin matrices (F, J, 4, 4), joint positions (F, B, 3))``.

    ``skeleton``: the bones that move (default ``model.skeleton``); another
    skeleton drives the model's joints by ``.mot`` index
    (:func:`preview.posing.skin.posed_skin_matrices`), and model joints it has no
    bone for are reported through ``warn`` and follow its root. The joint
    positions are ``skeleton``'s, checked as :func:`pose_motion` checks them.
    """
    from preview.posing.skin import posed_skin_matrices

    skeleton = model.skeleton if skeleton is None else skeleton
    posed = PosedMotion(motion, skeleton, times, channels=channels)
    check_pose_size(posed.frame_count, len(skeleton.names), source)
    check_skin_size(posed.frame_count, len(model.skeleton.names), source)
    positions = np.empty((posed.frame_count, len(skeleton.names), 3))
    matrices, unmapped = None, []
    # Sampled and posed once, a chunk at a time: the joints for the camera, the skin matrices for the mesh
    # (from world matrices without the rig's placement, which the mesh's own vertices are bound in).
    for first, pose, joints in checked_poses(posed, warn=warn, source=source):
        part = slice(first, first + len(joints))
        positions[part] = joints
        chunk, unmapped = posed_skin_matrices(Pose(pose.values, pose.parents).world(), skeleton, model.skeleton)
        if matrices is None:
            matrices = np.empty((posed.frame_count, *chunk.shape[1:]))
        matrices[part] = chunk
    if matrices is None:                          # no frames
        matrices = np.empty((0, len(model.skeleton.names), 4, 4))
    if unmapped and warn:
        bind = model.skeleton
        indices = [str(int(bind.indices[bind.names.index(name)])) for name in unmapped]
        warn(f"the skeleton has no bone with .mot index {', '.join(indices)} of the model's bones; "
             f"the vertices bound to {'it' if len(indices) == 1 else 'them'} follow its root")
    return matrices, positions


def textured_parts(model, textures: dict | None) -> list:
    """The :class:`~preview.render.mesh.TexturedPart` s of ``model``'s meshes whose texture index
    ``textures`` holds an image for ((H, W, 4) uint8, :func:`preview.model.texture.load_textures`) and that
    have UVs, over the vertices and triangles :meth:`~preview.posing.skin.Skin.from_meshes` lays out (mesh by mesh)."""
    from preview.render.mesh import TexturedPart

    parts, first, corner = [], 0, 0
    for mesh in model.meshes:
        n, t = len(mesh.positions), len(mesh.triangles)
        image = (textures or {}).get(mesh.texture)
        if image is not None and mesh.uvs is not None and n and t:
            parts.append(TexturedPart(first, first + n, corner, corner + t, np.asarray(mesh.uvs), image))
        first, corner = first + n, corner + t
    return parts


def model_renderer(motion: Motion, model, times=None, options=None, *, skeleton=None, bones: bool = False,
                   warn: Callable[[str], None] | None = log_warn, source: str | None = None,
                   model_source: str | None = None, pin: dict | None = None,
                   info: Callable[[str], None] | None = None, textures: dict | None = None):
    """A :class:`~preview.render.mesh.MeshRenderer` of ``model`` posed by ``motion`` (a context manager).

    ``skeleton`` as for :func:`pose_model`; ``bones``: draw the stick figure
    of that skeleton over the mesh. ``source`` names the motion in errors,
    ``model_source`` the model; ``pin`` and ``info`` as for :func:`figure_renderer`. ``textures``: texture
    index → (H, W, 4) uint8 image, on the meshes of that index (:func:`textured_parts`). Without
    ``options``, the defaults seen from the model's three-quarter view (:data:`~preview.view.options.MODEL_AZIMUTH`).
    """
    from preview.render.mesh import MeshRenderer
    from preview.view.follow import decide_follow
    from preview.view.options import MODEL_AZIMUTH, RenderOptions

    skin = model_skin(model, warn=warn, source=model_source)
    skeleton = model.skeleton if skeleton is None else skeleton
    matrices, positions = pose_model(motion, model, times, skeleton=skeleton, warn=warn, source=source)
    drawn = drawn_figure(positions, skeleton, warn)
    # A game model's root stays on the origin and its first drawn bone carries the motion: the camera
    # decides whether to follow, and follows, that bone, as it does for the stick figure.
    options = options or RenderOptions(azimuth=MODEL_AZIMUTH)
    options = decide_follow(drawn.positions, options, say=_info(info, warn))
    shown = drawn.positions
    root = shown[:, options.root] if 0 <= options.root < shown.shape[1] else positions[:, 0]
    return MeshRenderer(skin, matrices, options, root=root, figure=drawn if bones else None, pin=pin,
                        textures=textured_parts(model, textures))


def _info(info, warn):
    """Where a notice goes: ``info``, else the library's log (nowhere when ``warn`` is None: a caller
    that silences warnings hears no notices either)."""
    if info is not None or warn is None:
        return info
    from preview.log import info as log_info

    return log_info


def render_model_motion(motion: Motion, model, times=None, options=None, *, skeleton=None, bones: bool = False,
                        warn: Callable[[str], None] | None = log_warn, source: str | None = None,
                        model_source: str | None = None) -> Iterator[np.ndarray]:
    """Pose, skin and render a model: one (H, W, 3) uint8 picture per entry of ``times``.

    Arguments as for :func:`model_renderer`.
    """
    with model_renderer(motion, model, times, options, skeleton=skeleton, bones=bones, warn=warn, source=source,
                        model_source=model_source) as renderer:
        yield from renderer.frames()
