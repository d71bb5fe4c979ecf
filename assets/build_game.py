"""Build the bundled game files in assets/game/ from tests/support/creature.py.

    python assets/build_game.py

``creature.md`` is a small skinned lizard in Okami's MD model format and
``creature.dat`` an archive holding it (``0000.md``) with three motions
(``0001.mot`` walk, ``0002.mot`` look, ``0003.mot`` wag), byte for byte what
``support.creature`` builds with the project's writers. No real game file can
be shipped; these let the README's workflow (``list``, ``unpack``, rendering
from an archive) run on real bytes. tests/test_game_files.py checks that the
files here are what this script writes.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "tests")]   # preview, support.creature

from support.creature import creature_archive, creature_model  # noqa: E402


def main() -> None:
    out = HERE / "game"
    out.mkdir(exist_ok=True)
    for name, data in (("creature.md", creature_model()), ("creature.dat", creature_archive())):
        (out / name).write_bytes(data)
        print(f"wrote {out / name} ({len(data)} bytes)")


if __name__ == "__main__":
    main()
