"""The command-line application (nothing in the library imports it): :mod:`~rotflow.cli.main` holds the parser, the
error boundary and the exit codes, each command or group of commands a module of its own."""
