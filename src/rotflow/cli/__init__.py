"""The command-line application: ``rotflow`` and its commands (nothing in the library imports it).

:mod:`~rotflow.cli.main` holds the parser, the one error boundary and the exit codes; each command or
group of commands is a module of its own (:mod:`~rotflow.cli.pair` for interpolate/compare/check/view,
:mod:`~rotflow.cli.cohort`, :mod:`~rotflow.cli.warp`, :mod:`~rotflow.cli.batch`,
:mod:`~rotflow.cli.reproduce`).
"""
