"""The command line's defaults are the library's own objects (one home each), and taking them costs no GL:
preview.render is light until a renderer is used."""

from __future__ import annotations

import dataclasses

import pytest


def _picture(argv):
    from preview.cli.parser import build_parser

    return build_parser().parse_args(argv)


@pytest.mark.parametrize("argv", [["render", "a.mot", "-o", "a.gif"], ["check", "a.mot", "--golden", "g", "--update"],
                                  ["skeleton", "show", "rig.json", "-o", "rest.png"]])
def test_the_picture_defaults_are_render_options_objects(argv):
    from preview.view.options import RenderOptions

    args = _picture(argv)
    for name in ("size", "elevation", "distance", "zoom", "follow", "backend"):
        assert getattr(args, name) is getattr(RenderOptions, name), name
    assert args.azimuth is None             # chosen by what is drawn (render.options.default_azimuth)


def test_a_model_is_seen_from_three_quarters_and_a_stick_figure_from_the_front():
    from preview.cli.common import render_options
    from preview.view.options import MODEL_AZIMUTH, RenderOptions

    assert MODEL_AZIMUTH == 45.0 and RenderOptions.azimuth == 0.0
    assert render_options(_picture(["render", "a.mot", "--model", "m.md", "-o", "a.gif"])).azimuth == MODEL_AZIMUTH
    assert render_options(_picture(["render", "a.mot", "--skeleton", "s.json", "-o", "a.gif"])).azimuth == 0.0
    given = _picture(["render", "a.mot", "--model", "m.md", "--azimuth", "0", "-o", "a.gif"])
    assert render_options(given).azimuth == 0


def test_the_options_built_from_the_defaults_are_render_options_defaults():
    from preview.cli.common import render_options
    from preview.view.options import RenderOptions

    options = render_options(_picture(["render", "a.mot", "-o", "a.gif"]))
    # every field the command line sets, compared with a RenderOptions made without arguments
    assert dataclasses.asdict(options) == dataclasses.asdict(RenderOptions())


def test_the_backends_are_the_platforms_and_the_frame_rates_the_motions():
    from preview.cli.parser import build_parser
    from preview.mot.layout import FPS
    from preview.render.platform import BACKENDS

    subcommands = build_parser().subcommands
    render = subcommands["render"]
    backend = next(a for a in render._actions if a.dest == "backend")
    assert tuple(backend.choices) == BACKENDS
    assert render.get_default("fps") is FPS
    assert subcommands["encode"].get_default("fps") is FPS


def test_the_check_and_encode_defaults_are_the_library_objects():
    from preview.checks import compare
    from preview.cli.parser import build_parser
    from preview.convert import encode

    subcommands = build_parser().subcommands
    check, enc = subcommands["check"], subcommands["encode"]
    assert check.get_default("tolerance") is compare.DEFAULT_TOLERANCE
    assert check.get_default("max_share") is compare.DEFAULT_MAX_SHARE
    assert check.get_default("min_ssim") is compare.DEFAULT_MIN_SSIM
    assert enc.get_default("max_error") is encode.DEFAULT_MAX_ERROR
    family = next(a for a in enc._actions if a.dest == "family")
    assert family.choices is encode.FAMILIES


def test_a_size_given_on_the_line_is_still_parsed_and_checked():
    from preview.cli.common import parse_size, render_options
    from preview.errors import UsageError

    assert render_options(_picture(["render", "a.mot", "-o", "a.gif", "--size", "64x32"])).size == (64, 32)
    with pytest.raises(UsageError, match="outside 16..8192"):
        parse_size("8x8")
    with pytest.raises(UsageError, match="outside 16..8192"):
        parse_size((8, 8))                       # a tuple (a Namespace built by a program) is checked too
