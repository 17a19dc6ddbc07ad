"""Subcommands of the ``kinedyn`` command beyond the core ones in :mod:`kinedyn.cli`.

Each module ``kinedyn.commands.<name>`` defines ``register(sub, model_arg)``, which adds its
parser to the subparsers ``sub`` (``model_arg(parser)`` adds MODEL and the model options
``--tip`` and ``--param``, and ``--json``) and sets ``fn`` to the function that runs it;
:func:`kinedyn.cli.build_parser` finds every module of this package by itself. A command
builds its robot with ``cli._robot_of(args)``, the one place that reads MODEL, ``--tip`` and
``--param``; the other helpers shared by the commands (``_vector``, ``_fmt``, ``_emit``,
``CliError``) come from :mod:`kinedyn.cli` too, imported inside the functions.
"""
