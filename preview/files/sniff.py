"""What a file looks like from its first bytes, for errors that say what was given instead.

    bytes ──looks_like──▶ "a .mot motion", "a GIF picture", "a JSON file", … or None

A motion given as the skeleton, a JSON file given as an archive: the reader
of the kind expected fails, and the error is more use when it says what the
file is ("this is a .mot motion, not a skeleton") than where its own format
broke ("not UTF-8 text: byte 0x90"). Only signatures no file of another kind
starts with are used, so a guess here is never wrong about a file of ours.
"""

from __future__ import annotations

#: (bytes at offset 0, what a file starting with them is).
SIGNATURES = (
    (b"mtb3", "a .mot motion"),
    (b"mdb\0", "an MDB model"),
    (b"scr\0", "an MD or SCR model"),
    (b"GIF87a", "a GIF picture"),
    (b"GIF89a", "a GIF picture"),
    (b"\x89PNG\r\n\x1a\n", "a PNG picture"),
    (b"\xff\xd8\xff", "a JPEG picture"),
    (b"glTF", "a binary glTF file"),
    (b"PK\x03\x04", "a zip archive"),
    (b"\x1f\x8b", "a gzip file"),
)


def looks_like(data: bytes) -> str | None:
    """What ``data`` (a file's first bytes, a few dozen are enough) is, in words, or None when it
    is none of the kinds known here."""
    head = bytes(data[:64])
    for magic, kind in SIGNATURES:
        if head.startswith(magic):
            return kind
    if head[4:8] == b"ftyp":
        return "an MP4 video"
    if head.startswith(b"RIFF") and head[8:12] == b"WEBP":
        return "a WebP picture"
    text = head.removeprefix(b"\xef\xbb\xbf").lstrip(b" \t\r\n")
    if text[:1] in (b"{", b"["):
        return "a JSON file"
    if text[:9].upper() == b"HIERARCHY":
        return "a BVH rig"
    return None
