"""Command-line interface: ``herdkit <command> ...``.

Each command lives in its own module of this package with a ``register(subparsers)``
function that adds its parser and sets ``run=`` (a function of the parsed args that
returns the exit status). Bad input raises ``ValueError``/``TypeError`` with one
sentence; :func:`main` prints it to stderr and exits with status 2, no traceback.
"""

from __future__ import annotations

import importlib
import shlex
import sys

from ._common import HerdkitParser

__all__ = ["main", "COMMANDS"]

COMMANDS = ("simulate", "equilibrium", "design", "basin", "roa", "reproduce", "sweep")
"""Command modules, in the order ``herdkit --help`` lists them."""


def build_parser() -> HerdkitParser:
    from .._version import __version__

    parser = HerdkitParser(
        prog="herdkit",
        description="Planar herding of many evaders by one pursuer (Singh & Chakraborty).",
    )
    parser.add_argument("--version", action="version", version=f"herdkit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=HerdkitParser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f".{name}", __name__).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``herdkit`` console script; returns the exit status."""
    from ._common import merge_negative_pairs

    args_in = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(merge_negative_pairs(args_in))
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    args.command_line = shlex.join(["herdkit", *args_in])
    try:
        return int(args.run(args) or 0)
    except (ValueError, TypeError) as exc:
        print(f"herdkit {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"herdkit {args.command}: interrupted.", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
