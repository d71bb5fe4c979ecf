"""Read and write Okami ``.mot`` files (the ``mtb3`` motion container).

    bytes ──read.read_mot──▶ Motion (motion.py: Curve, Motion) ──write.write_mot──▶ bytes

    layout.py   the spec's tables as numpy dtypes, one row per curve family and per game; which game
    pghalf.py   the quantized family's 16-bit float
    motion.py   Curve and Motion, what a file holds decoded
    read.py     read_mot: bytes ──▶ Motion, with a byte offset in every error and warning
    write.py    write_mot: Motion ──▶ bytes, quantizing as each family asks

The layout follows ``mot-format.md``: an 8-byte header, 8-byte curve records
ending with a terminator record, then one data block per animated curve. Each
table of the spec is one numpy structured dtype, and each curve family is
one row of :data:`FAMILIES`; reader and writer share them, so they cannot
drift apart. God Hand's ``.mot``, from the same engine lineage, is one more
row of :data:`GAMES` (12-byte records with 4 flag bytes, the semi-precision
family at 48, the frame count stored without the +1); ``read_mot`` tells the
two apart where the record size against the data offsets leaves one reading.

Choices the spec leaves open (marked [guess] there) are named constants: the
pghalf subnormals (:func:`pghalf_to_float`), how far data blocks may overlap
(:data:`OVERLAP_LIMIT`, read.py), the writer's block alignment
(:data:`DATA_ALIGN`, write.py), and how the game is told from the bytes
(:func:`fitting_games`, :func:`guess_game`, layout.py). A record list without
its terminator is read with a warning (an error with ``strict=True``).

Import each name from its module (``from preview.mot.read import read_mot``);
the package itself exports nothing.
"""
