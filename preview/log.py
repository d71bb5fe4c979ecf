"""Warnings from the library, for whoever is listening.

    library code ──warn(message)──▶ logging.getLogger("preview") ──handler──▶ stderr, a test, a GUI

The library never prints. A warning is one line in words a user can act on
(the file and place it concerns, what was chosen instead); it goes to the
``preview`` logger at level WARNING, and the application decides how it
looks: the command line prints ``mot-preview: warning: <message>``, a test
can collect the records with pytest's ``caplog``, a program that embeds the
library can route them anywhere. With no handler installed, Python's last
resort handler prints the bare message on stderr, so nothing is lost.

Functions that warn take ``warn=`` (a callable of one string) where a caller
may want the messages for itself; its default is :func:`warn`.
"""

from __future__ import annotations

import logging

#: The logger every library warning goes to.
logger = logging.getLogger("preview")


def warn(message: str) -> None:
    """Report one warning line through the ``preview`` logger."""
    logger.warning(message)


def info(message: str) -> None:
    """Report one notice (a choice made for the user that is no problem: the camera follows the
    figure) through the ``preview`` logger, at level INFO."""
    logger.info(message)
