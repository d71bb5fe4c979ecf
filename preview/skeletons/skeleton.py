"""The :class:`Skeleton` value object, its constants, and bone sides from names or the rest pose.

    skeleton file dict ──schema.parse_skeleton──▶ Skeleton ──with_view──▶ Skeleton (up axis, units)

Nothing here reads a file; :mod:`.schema` builds a Skeleton from a checked
document and :mod:`.loader` picks the reader by file name.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from preview.errors import SkeletonError
from preview.skeletons.limits import NO_INDEX

# Okabe–Ito blue and vermillion, the pair most commonly told apart under all
# three colour-vision deficiencies; centre is a neutral grey, distinct from
# both in hue and from the blue in lightness. RGB in 0..1.
SIDE_COLORS = {
    "left": (0 / 255, 114 / 255, 178 / 255),  # #0072B2
    "right": (213 / 255, 94 / 255, 0 / 255),  # #D55E00
    "centre": (160 / 255, 160 / 255, 160 / 255),  # #A0A0A0
}

# The length units a skeleton's `units` may name, in metres. Any other text is
# kept as it is and drawn unscaled (with a warning); `--scale` converts those.
UNITS_IN_METRES = {
    "m": 1.0, "metre": 1.0, "metres": 1.0, "meter": 1.0, "meters": 1.0,
    "dm": 0.1, "cm": 0.01, "centimetre": 0.01, "centimetres": 0.01, "centimeter": 0.01, "centimeters": 0.01,
    "mm": 0.001, "millimetre": 0.001, "millimetres": 0.001, "millimeter": 0.001, "millimeters": 0.001,
    "km": 1000.0, "in": 0.0254, "inch": 0.0254, "inches": 0.0254, "ft": 0.3048, "foot": 0.3048, "feet": 0.3048,
}

# Each `up` axis as the rotation that turns it into the picture's +Y. Z up
# (Blender, 3ds Max, most CAD) maps (x, y, z) to (x, z, -y): +Z becomes +Y and
# the -Y such a rig faces becomes +Z, towards the default camera; the same
# conversion Blender's glTF exporter makes.
UP_AXES = {
    "y": np.eye(4),
    "z": np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]]),
}

# Rest-pose columns of `Skeleton.rest` and of a pose's last axis, in .mot
# channel order (mot.CHANNEL_NAMES): the JSON key and the default value.
REST_FIELDS = (("translation", 0.0), ("rotation", 0.0), ("scale", 1.0))


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A bone hierarchy in parents-first order.

    ``name``: the skeleton's name.
    ``names``: (B,) bone names, parents before children; among the orders that
    satisfy that, the one closest to the file's (the file's own when it is
    already parents-first).
    ``parents``: (B,) int64, position in ``names`` of each bone's parent, −1
    for the root; always ``parents[i] < i``.
    ``indices``: (B,) int64, the bone's ``.mot`` index (−1 the root, 0…N−1),
    :data:`NO_INDEX` where no curve addresses it.
    ``rest``: (B, 9) float64 rest pose, in ``.mot`` channel order: translation
    x y z (model units, relative to the parent), rotation x y z (radians, XYZ
    about fixed axes, R = Rz·Ry·Rx), scale x y z (factors).
    ``colors``: (B, 3) float64 RGB in 0..1, from the file or from the side.
    ``sides``: (B,) ``"left"``, ``"right"`` or ``"centre"``, from the file or
    guessed from the name (:func:`guess_side`).
    ``radii``: (B,) float64 joint-size hint in model units, NaN where not given.
    ``drawn``: (B,) bool, False for bones marked ``"draw": false`` (a
    motion root on the ground, say): no joint is drawn for them and no bone
    from them to their children. They still move their children.
    ``units``: the file's ``"units"`` (free text; the names in
    :data:`UNITS_IN_METRES` convert to metres), None when absent.
    ``up``: the model's up axis, ``"y"`` or ``"z"`` (:data:`UP_AXES`).
    ``placement``: (4, 4) float64 affine matrix or None (identity): the
    transform the whole rig sits in, in the model's own axes and units (a
    glTF scene's nodes above the skin; any matrix with last row 0 0 0 1,
    shear and mirroring included). Root bones' world matrices are
    ``placement · local``.
    ``scale``: metres per model unit given by the caller (``--scale``),
    overriding the units' factor; None to take it from ``units``.

    The picture, ``dump --skeleton`` and the glTF export see the rig through
    :attr:`world_placement`: unit factor · up rotation · placement.

    Arrays made by :func:`parse_skeleton` are read-only.
    """

    name: str
    names: list[str]
    parents: np.ndarray
    indices: np.ndarray
    rest: np.ndarray
    colors: np.ndarray
    sides: list[str]
    radii: np.ndarray
    units: str | None = None
    drawn: np.ndarray | None = None
    up: str = "y"
    placement: np.ndarray | None = None
    scale: float | None = None

    def __post_init__(self):
        if self.drawn is None:
            object.__setattr__(self, "drawn", _frozen(np.ones(len(self.names), dtype=bool)))

    @property
    def unit_factor(self) -> float:
        """Metres per model unit: ``scale`` if given, else from ``units`` (1 when unknown or absent)."""
        if self.scale is not None:
            return float(self.scale)
        return UNITS_IN_METRES.get((self.units or "").strip().lower(), 1.0)

    @property
    def world_placement(self) -> np.ndarray:
        """(4, 4) float64: model frame to the picture's (Y up, metres where the units are known)."""
        placement = np.eye(4) if self.placement is None else np.asarray(self.placement, dtype=np.float64)
        scale = np.diag([self.unit_factor] * 3 + [1.0])
        return scale @ UP_AXES[self.up] @ placement

    def __len__(self) -> int:
        return len(self.names)

    def bones_for_indices(self, mot_indices) -> np.ndarray:
        """Positions in ``names`` of the bones with these ``.mot`` indices.

        ``mot_indices``: int array of any shape. Returns int64 of the same
        shape, −1 where no bone has that index (:data:`NO_INDEX` included).
        """
        query = np.asarray(mot_indices, dtype=np.int64)
        indexed = np.flatnonzero(self.indices != NO_INDEX)
        if len(indexed) == 0:
            return np.full(query.shape, -1, dtype=np.int64)
        by_index = indexed[np.argsort(self.indices[indexed], kind="stable")]
        sorted_indices = self.indices[by_index]
        at = np.minimum(np.searchsorted(sorted_indices, query), len(by_index) - 1)
        return np.where(sorted_indices[at] == query, by_index[at], -1)

    def bone_for_index(self, mot_index: int) -> int | None:
        """Position in ``names`` of the bone with this ``.mot`` index, None if there is none."""
        position = int(self.bones_for_indices(mot_index))
        return None if position < 0 else position

    def to_json(self) -> dict:
        """This skeleton in the file format, ready for ``json.dump``.

        Written parents-first, and minimal: defaults (zero rotation, unit scale,
        a side the name already implies, the side's own colour) are left out,
        so ``parse_skeleton(s.to_json())`` gives back the same arrays.
        """
        bones = []
        for i, name in enumerate(self.names):
            bone = {"name": name}
            if self.indices[i] != NO_INDEX:
                bone["index"] = int(self.indices[i])
            bone["parent"] = self.names[self.parents[i]] if self.parents[i] >= 0 else None
            for k, (key, default) in enumerate(REST_FIELDS):
                values = self.rest[i, 3 * k:3 * k + 3]
                if key == "translation" or np.any(values != default):
                    bone[key] = [float(v) for v in values]
            if self.sides[i] != guess_side(name):
                bone["side"] = self.sides[i]
            if np.any(self.colors[i] != SIDE_COLORS[self.sides[i]]):
                bone["color"] = [float(v) for v in self.colors[i]]
            if not np.isnan(self.radii[i]):
                bone["radius"] = float(self.radii[i])
            if not self.drawn[i]:
                bone["draw"] = False
            bones.append(bone)
        out = {"name": self.name, "up": self.up}
        placement = self.placement
        if self.scale is not None:
            # A scale given by the caller: written as metres, the factor folded into the
            # placement (a uniform scale commutes with the up rotation).
            out["units"] = "m"
            placement = np.diag([float(self.scale)] * 3 + [1.0]) @ (np.eye(4) if placement is None else placement)
        elif self.units is not None:
            out["units"] = self.units
        if placement is not None:
            out["placement"] = [[float(v) for v in row] for row in placement]
        out["bones"] = bones
        return out


def _frozen(a: np.ndarray) -> np.ndarray:
    # Skeleton is frozen; so are its arrays, as one skeleton is shared by
    # every pose made from it.
    a.setflags(write=False)
    return a


#: Metres per model unit a skeleton may be given (--scale, a golden set's skeleton_view), inclusive.
SCALE_RANGE = (1e-6, 1e6)


def with_view(skeleton: Skeleton, *, up: str | None = None, scale: float | None = None, warn=None) -> Skeleton:
    """``skeleton`` with its up axis and unit factor replaced where given (``--up``, ``--scale``).

    ``warn`` hears about units it cannot convert when no ``scale`` is given.
    Raises :class:`SkeletonError` for an unknown axis or a scale that is not
    a positive finite number.
    """
    from dataclasses import replace

    if up is not None and up not in UP_AXES:
        raise SkeletonError(f"--up {up!r}: expected one of {', '.join(UP_AXES)}")
    if scale is not None and not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1]:
        raise SkeletonError(f"--scale {scale:g}: expected a positive number, {SCALE_RANGE[0]:g} to {SCALE_RANGE[1]:g} "
                            "(metres per model unit)")
    if (scale is None and warn and skeleton.units is not None
            and skeleton.units.strip().lower() not in UNITS_IN_METRES):
        warn(f"units {skeleton.units!r} are not a unit this tool knows ({', '.join(list(UNITS_IN_METRES)[:8])} …); "
             "lengths are drawn unscaled (--scale F sets metres per unit)")
    if up is None and scale is None:
        return skeleton
    return replace(skeleton, up=skeleton.up if up is None else up, scale=scale)


#: A rest pose larger than this, in metres, is taller than a building: likely centimetres or millimetres
#: read as metres [guess].
BUILDING_METRES = 20.0
#: A rest pose smaller than this, in metres, is smaller than a coin: likely a scale applied twice [guess].
COIN_METRES = 0.025
#: A rest pose whose height (Y) is under this share of its extent along Z, Z its longest, lies along the
#: ground: likely a Z-up rig read as Y up [guess; a long, low animal can look the same].
FLAT_SHARE = 0.25


def misread_hints(rest: np.ndarray, *, flat: bool = True) -> list[str]:
    """What looks misread about a rig, from its rest joints (B, 3) as drawn (metres, Y up): one line
    each, naming the option that would fix it. ``flat``: also look for a rest pose lying along the
    ground (for files that do not say which axis is up)."""
    extent = np.ptp(np.asarray(rest, dtype=np.float64), axis=0) if len(rest) else np.zeros(3)
    size = float(extent.max(initial=0.0))
    hints = []
    if size > BUILDING_METRES or 0 < size < COIN_METRES:
        factor = 10.0 ** round(math.log10(1.7 / size))       # the power of ten that makes a person-sized figure
        what = "taller than a building" if size > BUILDING_METRES else "smaller than a coin"
        hints.append(f"the rest pose is {size:.3g} m across, {what}; --scale F sets metres per model unit "
                     f"(--scale {factor:g} makes it {size * factor:.3g} m)")
    if flat and size > 0 and extent[2] == size and extent[1] < FLAT_SHARE * size:
        hints.append(f"the rest pose lies along the ground ({extent[1]:.3g} high, {extent[2]:.3g} along Z): a "
                     "Z-up rig? --up z stands it upright")
    return hints


# --------------------------------------------------------------------------
# Side guessing.

# Words of a bone name: runs of letters or digits, with camelCase and
# "LThigh"-style capitals split, so "LeftUpLeg" -> left, up, leg and
# "Bip01 L Thigh" -> bip01, l, thigh.
_WORD = re.compile(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|[0-9]+")
_SIDE_LETTERS = (("left", "l"), ("right", "r"))


# Names that say nothing about a bone: what importers make up for nameless nodes
# (``node12``) and tools' defaults (``Bone.003``, ``joint_7``).
NAMELESS = re.compile(r"(?:node|bone|joint|jnt)?[\s._:-]*\d*(?: \(node \d+\))?", re.IGNORECASE)


def mirror_sides(positions: np.ndarray, candidates, parents) -> dict[int, str]:
    """Sides of bones from where they stand: mirror pairs across a vertical plane through the origin.

    ``positions``: (B, 3) rest-pose world positions, Y up; ``candidates``:
    the bone positions to decide; ``parents``: (B,) as in :class:`Skeleton`.
    The plane is x = 0 or z = 0, whichever more candidates mirror across: a
    candidate whose mirror image is another candidate's position, within 1 %
    of the figure's size (exported rigs are symmetric to about a millimetre,
    the joints of a hand a few centimetres apart), each the other's nearest,
    is on a side. Which side is left follows from where the figure faces: the
    way its lowest tips (toes) point from their parents, else +Z for the
    x = 0 plane (the figure facing the default camera) and +X for z = 0; the
    figure's left is up × forward. Unpaired candidates are left out.
    """
    from scipy.spatial import cKDTree

    candidates = np.asarray(list(candidates), dtype=np.int64)
    if len(candidates) < 2:
        return {}
    positions = np.asarray(positions, dtype=np.float64)
    parents = np.asarray(parents, dtype=np.int64)
    points = positions[candidates]
    size = float(np.ptp(positions, axis=0).max()) or 1.0
    tolerance = 1e-2 * size
    best = None
    for axis in (0, 2):
        flip = np.ones(3)
        flip[axis] = -1.0
        distance, nearest = cKDTree(points).query(points * flip)
        off_plane = np.abs(points[:, axis]) > tolerance
        paired = ((distance <= tolerance) & off_plane & off_plane[nearest]
                  & (nearest[nearest] == np.arange(len(points))))
        if best is None or paired.sum() > best[1].sum():
            best = (axis, paired)
    axis, paired = best
    if not paired.any():
        return {}
    forward_axis = 2 - axis                                   # the other horizontal axis
    leaf = np.ones(len(positions), dtype=bool)
    leaf[parents[parents >= 0]] = False
    tips = [b for b in candidates[paired] if leaf[b] and parents[b] >= 0
            and positions[b, 1] <= positions[:, 1].min() + 0.25 * size]
    lean = sum(positions[b, forward_axis] - positions[parents[b], forward_axis] for b in tips)
    forward = np.zeros(3)
    forward[forward_axis] = -1.0 if lean < 0 else 1.0
    left = np.cross((0.0, 1.0, 0.0), forward)
    return {int(b): ("left" if float(positions[b] @ left) > 0 else "right")
            for b in candidates[paired]}


def guess_side(name: str) -> str:
    """``"left"``, ``"right"`` or ``"centre"`` from a bone name.

    The name is split into words at non-letters and at case changes
    (``LeftUpLeg`` -> left, up, leg; ``LThigh`` -> l, thigh). It is on a side
    when one of its words is that side's letter or starts with that side's
    name, case-insensitively: ``l_arm``, ``arm_L``, ``arm.l``, ``LeftArm``,
    ``leftarm``, ``Bip01 L Thigh``. Words that merely start with the letter
    (``leg``, ``lower``, ``rib``) do not count. A name naming both sides, or
    neither, is centre.
    """
    words = [w.lower() for w in _WORD.findall(name)]
    found = {side for side, letter in _SIDE_LETTERS for w in words if w == letter or w.startswith(side)}
    return found.pop() if len(found) == 1 else "centre"
