"""Bundled motions changed in one place, for checks that must fail.

    .mot ──turned_neck──▶ the same .mot with one bone turned at some keys
    .mot ──turned──▶ the same .mot with one bone's curve of one channel turned at every key
"""

from __future__ import annotations

import numpy as np

from preview.mot.read import read_mot
from preview.mot.write import write_mot


def turned_neck(source, target, degrees=25, bone=4, keys=slice(None)):
    """``source`` with the wolf's neck (or ``bone``) turned by ``degrees`` about Y at its ``keys``, written to
    ``target``."""
    motion = read_mot(source)
    neck = [c for c in motion.curves if c.bone == bone and c.channel_name == "rotation.y"][0]
    values = np.array(neck.values, dtype=np.float64)
    values[keys] += np.radians(degrees)
    neck.values = values.astype(np.asarray(neck.values).dtype)
    target.write_bytes(write_mot(motion))
    return target


def turned(source, target, bone: int, degrees: float, channel: str = "rotation.z"):
    """``source`` with one bone's ``channel`` curve turned by ``degrees`` at every key, written to ``target``."""
    motion = read_mot(source)
    (curve,) = [c for c in motion.curves if c.bone == bone and c.channel_name == channel]
    curve.values = (np.asarray(curve.values, dtype=np.float64) + np.radians(degrees)).astype(
        np.asarray(curve.values).dtype)
    target.write_bytes(write_mot(motion))
    return target
