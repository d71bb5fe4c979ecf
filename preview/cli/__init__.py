"""The ``mot-preview`` command line: argv ──parser──▶ Namespace ──commands──▶ library ──▶ exit status.

    parser.py     build_parser: options, help, defaults from their one home
    commands/     one module per sub-command, each taking the parsed arguments
    common.py     exit codes, warnings on stderr, argument → motion / skeleton / RenderOptions
    batch.py      several motions: render or check each, one summary line per motion
    main.py       main: dispatch, signals, one-line errors, exit status

The library (everything outside ``preview.cli``) never imports this package.
"""
