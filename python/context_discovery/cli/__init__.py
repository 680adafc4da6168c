"""The ``context-discovery`` command line: :mod:`.parser` reads the arguments
and dispatches, :mod:`.commands` holds what each subcommand does."""

from .parser import build_parser, main

__all__ = ["build_parser", "main"]
