"""Skeleton formats, one module per format, as trimesh's ``exchange/`` does it.

    path ──loader.load_skeleton──▶ READERS[kind]: schema (our JSON) | bvh | gltf | preview.model (game files)
         ──▶ skeleton file dict ──schema.parse_skeleton──▶ Skeleton (skeleton.py) ──with_view──▶ Skeleton

``limits`` is the leaf every reader imports (file size, bone count, the
parents-first order); no format imports the loader. This package's ``__init__``
imports nothing, so a reader can be imported alone.
"""
