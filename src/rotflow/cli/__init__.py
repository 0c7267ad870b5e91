"""The command-line application: ``rotflow`` and its commands (nothing in the library imports it).

:mod:`~rotflow.cli.main` holds the parser, the one error boundary and the exit codes; each command or
group of commands is a module of its own (:mod:`~rotflow.cli.pair` for compare/check and the pair
pipeline, :mod:`~rotflow.cli.outputs` for interpolate/view and the output-form registry,
:mod:`~rotflow.cli.cohort`, :mod:`~rotflow.cli.warp`, :mod:`~rotflow.cli.demo`, :mod:`~rotflow.cli.batch`,
:mod:`~rotflow.cli.reproduce`).
"""
