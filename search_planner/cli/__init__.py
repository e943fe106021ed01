"""The ``search-planner`` command line (docs/cli.md)."""

from search_planner.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
