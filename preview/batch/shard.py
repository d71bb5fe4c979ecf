"""Split a batch across CI machines: ``--shard K/N`` keeps the K-th of N deterministic shares of the motions.

    motions ──shard_motions(K, N)──▶ the motions of shard K (in the order given)

The split is round-robin over the motions sorted by file stem (the name a
batch already keys its outputs and golden sets by): the sorted list's
entries K−1, K−1+N, K−1+2N, … belong to shard K. So it does not depend on
the order the motions are given in, every motion is in exactly one shard,
and the shards' sizes differ by at most one. (Adding a motion moves the
ones after it to the next shard; a shard holds no state, so that is fine.)
"""

from __future__ import annotations

import re
from pathlib import Path

from preview.errors import UsageError


def parse_shard(text: str) -> tuple[int, int]:
    """``"2/4"`` → (2, 4): shard 2 of 4, counted from 1."""
    found = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text or "")
    if not found:
        raise UsageError(f"--shard {text!r}: expected K/N, e.g. 1/4 (shard K of N, counted from 1)")
    k, n = int(found.group(1)), int(found.group(2))
    if not 1 <= k <= n:
        raise UsageError(f"--shard {text}: expected 1 <= K <= N")
    return k, n


def shard_argument(text: str) -> str:
    """``--shard``'s argparse type: the text, once it parses (so a bad one fails before any work)."""
    import argparse

    try:
        parse_shard(text)
    except UsageError as exc:
        raise argparse.ArgumentTypeError(exc.message) from None
    return text.strip()


def shard_motions(motions: list[str], shard: str) -> list[str]:
    """The motions of ``shard`` ("K/N"), in the order given."""
    k, n = parse_shard(shard)
    ranked = sorted(range(len(motions)), key=lambda i: (Path(motions[i]).stem, motions[i]))
    keep = set(ranked[k - 1::n])
    return [m for i, m in enumerate(motions) if i in keep]


def shard_jobs(jobs: list, shard: str) -> list:
    """The jobs (each with ``.motion``) of ``shard``, in the order given."""
    keep = set(shard_motions([job.motion for job in jobs], shard))
    return [job for job in jobs if job.motion in keep]
