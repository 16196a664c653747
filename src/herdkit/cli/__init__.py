"""Command-line interface: ``herdkit <command> ...``.

Each command lives in its own module of this package with a ``register(subparsers)``
function that adds its parser and sets ``run=`` (a function of the parsed args that
returns the exit status). Bad input raises ``ValueError``/``TypeError`` with one
sentence; :func:`main` prints it to stderr and exits with status 2, no traceback.
The library names its arguments in backticks (`t_final`); :func:`main` rewrites each
name that is an option of the command into the option (`--t-final`), so the message
speaks of what the user typed.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shlex
import sys

from ._common import HerdkitParser

__all__ = ["main", "COMMANDS"]

COMMANDS = ("simulate", "equilibrium", "design", "basin", "roa", "reproduce", "sweep", "run", "study", "certify",
            "explore")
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


_NAME = re.compile(r"`([A-Za-z_][A-Za-z0-9_]*)`")


def option_names(parser: argparse.ArgumentParser) -> dict[str, str]:
    """Library argument name → the command's option string (``t_final`` → ``--t-final``)."""
    out: dict[str, str] = {}
    for action in parser._actions:
        longs = [o for o in action.option_strings if o.startswith("--")]
        if longs and action.dest not in out:
            out[action.dest] = longs[0]
    return out


def as_option_message(message: str, names: dict[str, str], aliases: dict[str, str] | None = None) -> str:
    """``message`` with each backticked library name that is an option of the command written as the option."""
    table = {**names, **(aliases or {})}

    def sub(m: re.Match) -> str:
        name = m.group(1)
        if name in table:
            return f"`{table[name]}`"
        return name.replace("_", " ")  # a library name that is no option of this command: plain words

    return _NAME.sub(sub, message)


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[command]
    raise KeyError(command)  # pragma: no cover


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
    args.given_options = {tok.split("=", 1)[0] for tok in args_in if tok.startswith("--")}
    try:
        return int(args.run(args) or 0)
    except (ValueError, TypeError) as exc:
        names = option_names(_subparser(parser, args.command))
        text = as_option_message(str(exc), names, getattr(args, "option_aliases", None))
        text = " ".join(text.split())  # one line
        print(f"herdkit {args.command}: error: {text}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"herdkit {args.command}: interrupted.", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (``herdkit ... | head``): stop quietly
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError:
        print(f"herdkit {args.command}: error: the computation ran out of memory; ask for a smaller problem "
              f"(fewer evaders, samples or grid cells).", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug: say so in one line (HERDKIT_DEBUG=1 shows the traceback)
        import os

        if os.environ.get("HERDKIT_DEBUG") == "1":
            raise
        print(f"herdkit {args.command}: internal error ({type(exc).__name__}: {exc}); this is a bug in herdkit, "
              f"please report it with the command line (HERDKIT_DEBUG=1 shows the traceback).", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
