"""What the parsers of the ``adcs`` subcommands share: a subcommand whose help text is its module's
docstring, laid out as written, and a required choice of action below it (``adcs bus decode``)."""
from __future__ import annotations

import argparse


def command_parser(sub: argparse._SubParsersAction, name: str, help: str, doc: str | None) -> argparse.ArgumentParser:
    """The parser of subcommand ``name``: ``help`` in the command list, ``doc`` (the module docstring) as
    its description, line breaks kept."""
    return sub.add_parser(name, help=help, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)


def actions(parser: argparse.ArgumentParser, dest: str, metavar: str = "ACTION") -> argparse._SubParsersAction:
    """A required choice below ``parser``, its name stored in ``dest``."""
    choice = parser.add_subparsers(dest=dest, metavar=metavar)
    choice.required = True
    return choice
