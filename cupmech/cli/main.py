"""cupmech command-line entry point (``cupmech`` / ``python -m cupmech``)."""

from __future__ import annotations

import argparse
import importlib
import sys

from cupmech.errors import CupmechInputError

__all__ = ["main", "COMMANDS"]

#: command modules in cupmech/cli/, in the order shown by --help
COMMANDS = (
    "design", "geometry", "terminal", "rectangle", "impact", "map", "calibrate",
    "reproduce", "plan", "perch", "validate",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        sys.stderr.write(f"cupmech: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cupmech", description="Contact and seal analysis of suction-cup perching grippers.")
    from cupmech import __version__

    parser.add_argument("--version", action="version", version=f"cupmech {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    for name in COMMANDS:
        try:
            mod = importlib.import_module(f"cupmech.cli.{name}")
        except ModuleNotFoundError as exc:  # command not built yet in this checkout
            if exc.name == f"cupmech.cli.{name}":
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except CupmechInputError as exc:
        sys.stderr.write(f"cupmech: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("cupmech: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
