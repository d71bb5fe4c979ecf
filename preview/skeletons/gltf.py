"""glTF 2.0 in: a bone hierarchy from a skin or a node tree.

    .glb / .gltf / .vrm ──read_gltf_skeleton──▶ skeleton file dict (``schema.parse_skeleton`` makes it a Skeleton)

The export side is :mod:`preview.convert.gltf_document`; the two share nothing but the format.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from preview.errors import SkeletonError
from preview.mot.layout import MAX_MOT_INDEX, ROOT_INDEX


def read_gltf_skeleton(path, *, skin: int | None = None, warn: Callable[[str], None] | None = None,
                       root: str | None = None) -> dict:
    """The bone hierarchy of a ``.glb``/``.gltf`` file as a skeleton file dict (see :func:`gltf_skeleton`).

    Only the JSON part is read (node transforms live there), so a ``.gltf``
    whose buffers are separate files needs none of them (a VRM avatar is a
    ``.glb`` under another name). ``skin``, ``root`` and ``warn`` as for
    :func:`gltf_skeleton`. Raises :class:`SkeletonError` naming the file.
    """
    import pygltflib

    from preview.skeletons.limits import read_limited

    name = os.fspath(path)
    data = read_limited(name)
    check_limits(data, name)
    try:
        if data[:4] == b"glTF":
            document = pygltflib.GLTF2.load_from_bytes(data)
        else:
            document = pygltflib.GLTF2.from_json(data.decode("utf-8-sig"))
    except Exception as exc:  # a third-party parser on untrusted bytes: any failure means a bad file
        detail = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise SkeletonError(f"cannot read as glTF 2.0: {detail}", file=name) from None
    if document is None:
        raise SkeletonError("cannot read as glTF 2.0", file=name)
    try:
        return gltf_skeleton(document, file=name, name=os.path.splitext(os.path.basename(name))[0] or "skeleton",
                             skin=skin, warn=warn, root=root)
    except (TypeError, ValueError, AttributeError, KeyError) as exc:
        # pygltflib keeps whatever types the JSON had; a value of the wrong kind that the
        # checks in gltf_skeleton did not foresee still means a broken file, not a bug here.
        raise SkeletonError(f"unexpected glTF structure: {type(exc).__name__}: {str(exc)[:120]}",
                            file=name) from None


#: Most entries a glTF's top-level arrays (nodes, accessors, meshes, …) may hold, and most bytes a
#: buffer may claim: far above any rig, and checked on the JSON, before pygltflib decodes a Python
#: object per entry (200 000 trivial accessors took it 50 s of CPU).
MAX_ENTRIES = 65_536
MAX_BUFFER_BYTES = 2**30


def _json_part(data: bytes):
    """The JSON of a .gltf, or of a .glb's first chunk, decoded with the standard library; None when
    it cannot be (pygltflib then says why)."""
    import json
    import struct

    if data[:4] == b"glTF":
        if len(data) < 20:
            return None
        length, kind = struct.unpack_from("<I4s", data, 12)
        if kind != b"JSON":
            return None
        data = data[20:20 + length]
    try:
        return json.loads(data.decode("utf-8-sig"))
    except (ValueError, RecursionError):
        return None


def check_limits(data: bytes, file: str) -> None:
    """Refuse, before decoding, a glTF whose JSON lists more than :data:`MAX_ENTRIES` of anything
    or a buffer of more than :data:`MAX_BUFFER_BYTES`: SkeletonError at the JSON path."""
    from preview.skeletons.limits import MAX_BONES

    document = _json_part(data)
    if not isinstance(document, dict):
        return
    for key, value in document.items():
        limit = MAX_BONES if key == "nodes" else MAX_ENTRIES
        if isinstance(value, list) and len(value) > limit:
            raise SkeletonError(f"{len(value)} {key}; at most {limit} are supported", file=file, path=f"$.{key}")
    buffers = document.get("buffers")
    for i, buffer in enumerate(buffers if isinstance(buffers, list) else []):
        size = buffer.get("byteLength") if isinstance(buffer, dict) else None
        if isinstance(size, (int, float)) and not isinstance(size, bool) and size > MAX_BUFFER_BYTES:
            raise SkeletonError(f"a buffer of {size:.0f} bytes; at most {MAX_BUFFER_BYTES // 2**20} MiB are supported",
                                file=file, path=f"$.buffers[{i}].byteLength")


def _node_vector(node, i: int, key: str, n: int, default, fail) -> np.ndarray:
    """Node ``i``'s ``key`` (translation, rotation, scale, matrix) as n finite float64, or ``default``."""
    value = getattr(node, key)
    if value is None:
        return np.array(default, dtype=np.float64)
    try:
        v = np.array(value, dtype=np.float64).reshape(n)
    except (TypeError, ValueError):
        fail(f"expected {n} numbers", f"$.nodes[{i}].{key}")
    if not np.all(np.isfinite(v)):
        fail("expected finite numbers", f"$.nodes[{i}].{key}")
    return v


def node_matrix(node, i: int, fail) -> np.ndarray:
    """A node's local transform as a (4, 4) float64 matrix: its ``matrix``, or T · R · S.

    Exact for any matrix (shear and mirroring included), as the scene graph
    multiplies them; ``fail(message, json_path)`` reports bad values.
    """
    if node.matrix is not None:
        m = _node_vector(node, i, "matrix", 16, None, fail).reshape(4, 4).T     # stored column by column
        if not np.allclose(m[3], (0, 0, 0, 1), atol=1e-6):
            fail("expected an affine matrix (last row 0 0 0 1)", f"$.nodes[{i}].matrix")
        m[3] = (0.0, 0.0, 0.0, 1.0)
        return m
    q = _node_vector(node, i, "rotation", 4, (0.0, 0.0, 0.0, 1.0), fail)
    if np.linalg.norm(q) < 1e-12:
        fail("expected a unit quaternion, found length 0", f"$.nodes[{i}].rotation")
    m = np.eye(4)
    m[:3, :3] = Rotation.from_quat(q).as_matrix() * _node_vector(node, i, "scale", 3, (1.0, 1.0, 1.0), fail)
    m[:3, 3] = _node_vector(node, i, "translation", 3, (0.0, 0.0, 0.0), fail)
    return m


def _node_rest(node, i: int, fail) -> list[float]:
    """A node's local transform as the nine ``.mot`` channels (translation, Euler XYZ radians, scale)."""
    def vector(value, n, key, default):
        return _node_vector(node, i, key, n, default, fail)

    matrix = vector(node.matrix, 16, "matrix", np.eye(4).reshape(16))
    if not np.allclose(matrix, np.eye(4).reshape(16)):
        m = matrix.reshape(4, 4).T                                       # glTF stores it column by column
        if not np.allclose(m[3], (0, 0, 0, 1), atol=1e-6):
            fail("expected an affine matrix (last row 0 0 0 1)", f"$.nodes[{i}].matrix")
        linear = m[:3, :3]
        scale = np.linalg.norm(linear, axis=0)
        if np.any(scale < 1e-12):
            fail("a matrix with a zero scale has no rotation to read", f"$.nodes[{i}].matrix")
        if np.linalg.det(linear) < 0:
            scale[0] = -scale[0]
        rotation = linear / scale
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-5):
            fail("the matrix shears; expected translation, rotation and scale only", f"$.nodes[{i}].matrix")
        translation, quat = m[:3, 3], Rotation.from_matrix(rotation)
    else:
        translation = vector(node.translation, 3, "translation", (0.0, 0.0, 0.0))
        q = vector(node.rotation, 4, "rotation", (0.0, 0.0, 0.0, 1.0))
        if np.linalg.norm(q) < 1e-12:
            fail("expected a unit quaternion, found length 0", f"$.nodes[{i}].rotation")
        quat = Rotation.from_quat(q)
        scale = vector(node.scale, 3, "scale", (1.0, 1.0, 1.0))
    with warnings.catch_warnings():
        # At ±90° about Y the angles are not unique; scipy picks one that gives the same rotation.
        warnings.simplefilter("ignore", UserWarning)
        euler = quat.as_euler("xyz")
    return [float(x) for x in (*translation, *euler, *scale)]


def gltf_skeleton(document, *, file: str | None = None, name: str = "skeleton", skin: int | None = None,
                  warn: Callable[[str], None] | None = None, root: str | None = None) -> dict:
    """The bone hierarchy of a parsed glTF (``pygltflib.GLTF2``) as a skeleton file dict.

    Which nodes are bones: skin ``skin``'s joints (default the skin with the
    most joints, the first of those),
    joined up through the nodes between them and their lowest common ancestor
    when they have more than one top joint; without a skin, the whole tree
    under node ``root`` (``--root``: a node index or name), else under the
    default scene's root node, the one with the most nodes below it where
    there are several (said through ``warn``). The nodes above the top bone
    count too: the product of their matrices (TRS or ``matrix``, exactly)
    becomes the skeleton's ``placement``, so joint world positions equal the
    scene graph's. Bones are listed in node order, except that a
    parent always comes before its children. A node's ``matrix`` or
    translation / rotation / scale becomes its rest pose (the quaternion as
    Euler XYZ angles via scipy). Names are the node names; a nameless node is
    ``node<i>``, and a name used twice is made unique as ``<name> (node <i>)``.

    ``.mot`` indices: from the nodes' ``extras.mot_index`` where any bone has
    one (mot-preview's own export writes them, and ``extras.draw`` false for a
    bone not drawn), otherwise the root −1 and the
    others 0, 1, … in the listed order (up to 127; later bones get none). Units are metres, as glTF
    defines them.

    Every choice made for the user is one line through ``warn``: the skin
    used when there are others with other joints, the node tree used when
    there is no skin, bones left without a ``.mot`` index, nameless or
    repeated node names.
    """
    from preview.skeletons.limits import MAX_BONES, parents_first

    def fail(message: str, where: str | None = None):
        raise SkeletonError(message, file=file, path=where)

    nodes = list(document.nodes or [])
    if not nodes:
        fail("no nodes; expected a skin or a node tree", "$.nodes")
    if len(nodes) > MAX_BONES:
        fail(f"{len(nodes)} nodes; at most {MAX_BONES} are supported", "$.nodes")
    parent = np.full(len(nodes), -1, dtype=np.int64)
    for i, node in enumerate(nodes):
        if node.children is not None and not isinstance(node.children, list):
            fail("expected a list of node indices", f"$.nodes[{i}].children")
        for k, child in enumerate(node.children or []):
            if not isinstance(child, int) or not 0 <= child < len(nodes) or child == i:
                fail(f"expected a node index 0..{len(nodes) - 1} other than {i}, found {child!r}",
                     f"$.nodes[{i}].children[{k}]")
            if parent[child] >= 0:
                fail(f"node {child} is a child of both node {parent[child]} and node {i}; glTF nodes have "
                     "one parent", f"$.nodes[{i}].children[{k}]")
            parent[child] = i

    def chain(i: int) -> list[int]:
        """Node i and its ancestors, up to a root."""
        out = [i]
        while parent[out[-1]] >= 0:
            out.append(int(parent[out[-1]]))
            if len(out) > len(nodes):
                fail(f"node {i} is its own ancestor (a cycle of children)", f"$.nodes[{i}]")
        return out

    notes: list[str] = []     # said once the file has been read without error

    def say(message: str):
        notes.append(f"{file}: {message}" if file else message)

    def skin_joints(k: int, check: bool = True) -> list:
        """Skin k's joints; a broken list fails when it is the skin used, and is empty otherwise."""
        joints = skins[k].joints
        if (not isinstance(joints, list) or not joints
                or not all(isinstance(j, int) and 0 <= j < len(nodes) for j in joints)):
            if not check:
                return []
            fail(f"expected a list of node indices 0..{len(nodes) - 1}", f"$.skins[{k}].joints")
        return joints

    def label(items, k: int) -> str:
        named = items[k].name if isinstance(items[k].name, str) and items[k].name.strip() else None
        return f"{k} ({named!r})" if named else str(k)

    skins = list(document.skins or [])
    if root is not None and skins:
        fail(f"--root {root}: the file has skins, whose joints are the bones; --skin N picks one", "$.skins")
    if skin is not None and not 0 <= skin < len(skins):
        fail(f"--skin {skin}: the file has {len(skins) or 'no'} skin{'' if len(skins) == 1 else 's'}"
             + (f"; expected 0..{len(skins) - 1}" if skins else ""), "$.skins")
    if skins:
        # Meshes of one character often have a skin each, some over part of the skeleton
        # only (a face); the skin with the most joints is the likeliest whole rig.
        chosen = skin if skin is not None else max(range(len(skins)),
                                                   key=lambda k: (len(set(skin_joints(k, False))), -k))
        # A node our export adds for vertices that stay at rest is no bone: it sits above the rig.
        joints = [j for j in skin_joints(chosen)
                  if not (isinstance(nodes[j].extras, dict) and nodes[j].extras.get("rest_joint") is True)]
        if not joints:
            fail("the skin's only joint is a rest node; expected bones", f"$.skins[{chosen}].joints")
        members = set(joints)
        others = [k for k in range(len(skins)) if k != chosen and not set(skin_joints(k, False)) <= members]
        if others and skin is None:
            say(f"{len(skins)} skins; using skin {label(skins, chosen)} ({len(members)} joints), not "
                + ", ".join(f"{label(skins, k)} ({len(set(skin_joints(k, False)))} joints)" for k in others)
                + "; --skin N picks another")
        tops = [j for j in dict.fromkeys(joints) if parent[j] < 0 or int(parent[j]) not in members]
        if len(tops) > 1:
            chains = [chain(t) for t in tops]
            common = set(chains[0]).intersection(*map(set, chains[1:]))
            if not common:
                fail(f"the skin's top joints {', '.join(map(str, tops[:4]))} have no common ancestor node; "
                     "expected one bone hierarchy", f"$.skins[{chosen}].joints")
            lowest = next(n for n in chains[0] if n in common)
            for c in chains:
                members.update(c[:c.index(lowest) + 1])
            root = lowest
        else:
            root = tops[0]
            chain(root)
    else:
        scenes = list(document.scenes or [])
        scene = document.scene if isinstance(document.scene, int) and 0 <= document.scene < len(scenes) else 0
        roots = scenes[scene].nodes if scenes else [i for i in range(len(nodes)) if parent[i] < 0]
        if not isinstance(roots, list):
            fail("expected a list of node indices", f"$.scenes[{scene}].nodes")
        for k, top in enumerate(roots):
            if not isinstance(top, int) or not 0 <= top < len(nodes):
                fail(f"expected a node index 0..{len(nodes) - 1}, found {top!r}", f"$.scenes[{scene}].nodes[{k}]")
        members = None
        if root is not None:
            root = _named_node(nodes, root, fail)
            say(f"no skin; using the node tree under node {label(nodes, root)} (--root)")
        elif not roots:
            fail("no root nodes and no skin; expected a skin, or a root node holding the bone hierarchy",
                 f"$.scenes[{scene}].nodes" if scenes else "$.nodes")
        else:
            size = _tree_sizes(parent)
            root = max(roots, key=lambda r: (size[r], -roots.index(r)))
            others = [r for r in roots if r != root]
            say(f"no skin; using the node tree under node {label(nodes, root)}"
                + (f" ({size[root]} nodes), the largest of {len(roots)} root nodes (also "
                   + ", ".join(f"{label(nodes, r)}: {size[r]}" for r in others[:3])
                   + (" …" if len(others) > 3 else "") + "); --root NODE picks another" if others else ""))
    placement = _placement(nodes, chain(root)[1:], fail)

    # Bones in node order, parents moved before their children (the order parse_skeleton keeps).
    below = set()
    stack = [root]
    while stack:
        i = stack.pop()
        if i in below:
            fail("the node tree has a cycle of children", "$.nodes")
        below.add(i)
        stack.extend(c for c in (nodes[i].children or []) if members is None or c in members)
    listed = sorted(below)
    at = {node: k for k, node in enumerate(listed)}
    local_parent = np.array([-1 if i == root else at[int(parent[i])] for i in listed], dtype=np.int64)
    order = [listed[k] for k in parents_first(local_parent, [str(i) for i in listed], fail)]

    names: dict[int, str] = {}
    used: set[str] = set()
    nameless, repeated = [], []
    for i in order:
        bone_name = nodes[i].name if isinstance(nodes[i].name, str) and nodes[i].name.strip() else None
        if bone_name is None:
            bone_name = f"node{i}"
            nameless.append(i)
        if bone_name in used:
            bone_name = f"{bone_name} (node {i})"
            repeated.append(i)
        used.add(bone_name)
        names[i] = bone_name
    if nameless:
        say(f"{len(nameless)} of {len(order)} bones have no name; they are called node<i> after their node "
            f"index ({', '.join(names[i] for i in nameless[:3])}{' …' if len(nameless) > 3 else ''})")
    if repeated:
        say(f"{len(repeated)} bone names are used twice; the later ones are called '<name> (node <i>)' "
            f"({', '.join(repr(names[i]) for i in repeated[:3])}{' …' if len(repeated) > 3 else ''})")

    def mot_index(i: int):
        extras = nodes[i].extras
        value = extras.get("mot_index") if isinstance(extras, dict) else None
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or not ROOT_INDEX <= value <= MAX_MOT_INDEX):
            fail(f"expected an integer {ROOT_INDEX}..{MAX_MOT_INDEX}, found {value!r}",
                 f"$.nodes[{i}].extras.mot_index")
        return value

    def drawn(i: int) -> bool:
        extras = nodes[i].extras
        value = extras.get("draw", True) if isinstance(extras, dict) else True
        if not isinstance(value, bool):
            fail(f"expected true or false, found {value!r}", f"$.nodes[{i}].extras.draw")
        return value

    stored = {i: mot_index(i) for i in order}
    use_stored = any(v is not None for v in stored.values())
    if not use_stored and len(order) - 1 > MAX_MOT_INDEX + 1:
        say(f"{len(order) - MAX_MOT_INDEX - 2} of {len(order)} bones get no .mot index: a .mot addresses "
            f"{ROOT_INDEX}..{MAX_MOT_INDEX}, given "
            "in node order; --index-map chooses which bones get one")
    bones = []
    for position, i in enumerate(order):
        bone = {"name": names[i]}
        index = stored[i] if use_stored else position - 1
        if index is not None and index <= MAX_MOT_INDEX:
            bone["index"] = index
        bone["parent"] = None if i == root else names[int(parent[i])]
        rest = _node_rest(nodes[i], i, fail)
        bone["translation"] = rest[0:3]
        if any(rest[3:6]):
            bone["rotation"] = rest[3:6]
        if any(v != 1.0 for v in rest[6:9]):
            bone["scale"] = rest[6:9]
        if not drawn(i):
            bone["draw"] = False
        bones.append(bone)
    for note in notes if warn else ():
        warn(note)
    out = {"name": name, "up": "y", "units": "metres"}
    if placement is not None:
        out["placement"] = placement.tolist()
    out["bones"] = bones
    return out


def _named_node(nodes, key: str, fail) -> int:
    """The node ``--root`` names: an index, or a node's name (the first node of that name)."""
    text = str(key).strip()
    if text.isdigit() and int(text) < len(nodes):
        return int(text)
    for i, node in enumerate(nodes):
        if node.name == text:
            return i
    fail(f"--root {key}: no node with that index (0..{len(nodes) - 1}) or name", "$.nodes")


def _tree_sizes(parent: np.ndarray) -> np.ndarray:
    """How many nodes each node's tree holds (itself included); nodes in a cycle of children count nowhere."""
    size = np.zeros(len(parent), dtype=np.int64)
    for i in range(len(parent)):
        seen, n = [], i
        while n >= 0 and len(seen) <= len(parent):
            seen.append(n)
            n = int(parent[n])
        if n < 0:
            size[seen] += 1
    return size


def _placement(nodes, above: list[int], fail) -> np.ndarray | None:
    """The product of the matrices of the nodes ``above`` the top bone (nearest first); None for identity."""
    m = np.eye(4)
    for i in reversed(above):
        m = m @ node_matrix(nodes[i], i, fail)
    if np.allclose(m, np.eye(4), rtol=0, atol=1e-12):
        return None
    if not abs(np.linalg.det(m[:3, :3])) > 1e-300:
        fail(f"the nodes above the skeleton ({', '.join(map(str, above))}) scale it to nothing "
             "(a zero scale); expected an invertible transform", f"$.nodes[{above[0]}]")
    return m
