"""Okami's model files: a character's skeleton and its skinned meshes.

    .mdb / .md / .scr bytes ──read.read_model──▶ Model (Skeleton + ModelMesh …)
    bone table ──bones.skeleton_document──▶ skeleton JSON ──skeleton.parse_skeleton──▶ Skeleton
    tables ──write.write_mdb / write_container──▶ bytes    (tests and the bundled assets)

    layout.py   the tables as numpy dtypes, strip flags and scales, MD and SCR variants
    bones.py    the bone table as a skeleton file: names, .mot indices, sides
    read.py     read_model / load_model: bytes ──▶ Model, a byte offset in every error
    write.py    write_mdb / write_container: tables ──▶ bytes

The layouts are in ``docs/model-format.md``; every table there is one numpy
structured dtype (layout.py), shared by reader and writer. An **MDB** is one model:
a bone table and meshes. An **MD** (container version 0) or **SCR** (version 1)
holds several MDBs, one per entry, each with a placement; the entries of an MD
share one skeleton, the entries of an SCR are separate objects.

Reading is strict about structure: every count is checked against the bytes
that remain before anything is allocated, every offset against the file, and
each problem is a :class:`ModelFormatError` with its byte offset. Values are
tolerated with a warning (``Model.warnings``): over-bright colours, weights
that do not sum to one, strip flags nobody knows.

The skeleton a model gives has no names in the file: the implicit root is
``"root"`` (``.mot`` index −1), MDB bone *i* is ``"i"`` (``.mot`` index *i*),
and sides are guessed from the rest positions (:func:`guess_sides`).

Import each name from its module (``from preview.model.read import load_model``);
the package itself exports nothing.
"""
