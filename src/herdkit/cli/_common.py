"""Shared pieces of the command line: the parser, argument types, parameter options, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from typing import Any, NoReturn

from ..params import DEFAULT_KAPPA, PAPER_EXAMPLE, HerdingParams

__all__ = [
    "HerdkitParser",
    "real",
    "positive_real",
    "positive_int",
    "nonnegative_real",
    "integer",
    "add_law_arguments",
    "add_kappa_argument",
    "given",
    "kappa_from_args",
    "params_from_args",
    "emit_json",
    "merge_negative_pairs",
    "point",
]


class HerdkitParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one sentence on stderr and exit status 2.

    Options must be typed in full (no abbreviations): ``--rad`` is not ``--radius``.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        msg = message[0].upper() + message[1:] if message else message
        msg = msg.rstrip(".")
        if "--" not in msg:  # e.g. an extra value: point at the usage
            msg += f" (see {self.prog} --help)"
        self.exit(2, f"{self.prog}: error: {msg}.\n")


def real(text: str) -> float:
    """A finite real number."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_real(text: str) -> float:
    value = real(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def nonnegative_real(text: str) -> float:
    value = real(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected zero or a positive number, got {text!r}")
    return value


def integer(text: str) -> int:
    """An integer (any sign; the command checks its range)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


_PAIR = re.compile(r"^\s*([^,]+),([^,]+)\s*$")


def point(text: str) -> tuple[float, float]:
    """``X,Y`` with two finite numbers."""
    m = _PAIR.match(text)
    if not m:
        raise argparse.ArgumentTypeError(f"expected X,Y with two finite numbers, got {text!r}")
    try:
        x, y = real(m.group(1)), real(m.group(2))
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected X,Y with two finite numbers, got {text!r}") from None
    return (x, y)


_NUMERIC_PAIR = re.compile(r"^-[0-9.]")


def merge_negative_pairs(argv: list[str], options: tuple[str, ...] = ("--evader",)) -> list[str]:
    """Let ``--evader -0.35,0.35`` through: argparse would take the value for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok in options and i + 1 < len(argv) and _NUMERIC_PAIR.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def add_law_arguments(parser: argparse.ArgumentParser, *, omega: bool = True) -> None:
    """--k --omega --R --k1, each defaulting to the paper's worked example (:data:`herdkit.params.PAPER_EXAMPLE`).

    ``omega=False`` leaves out --omega (a command that designs it).
    """
    d = PAPER_EXAMPLE
    g = parser.add_argument_group("herding law (defaults: the paper's worked example)")
    g.add_argument("--k", type=positive_real, default=d["k"], help=f"repulsion strength k > 0: evader speed k/d^2 (default {d['k']:g})")
    if omega:
        g.add_argument("--omega", type=positive_real, default=d["omega"], help=f"pursuer angular velocity omega > 0 (default {d['omega']:g})")
    g.add_argument("--R", type=positive_real, default=d["R"], help=f"initial pursuer radius R > 0 (default {d['R']:g})")
    g.add_argument("--k1", type=nonnegative_real, default=d["k1"],
                   help=f"spiral feedback gain k1 >= 0; 0 is the circle law (default {d['k1']:g}, the spiral law)")


def add_kappa_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """--kappa, default :data:`herdkit.params.DEFAULT_KAPPA` where the command needs one (resolved by :func:`kappa_from_args`)."""
    parser.add_argument("--kappa", type=positive_real, default=None, help=f"{help} (default {DEFAULT_KAPPA:g})")


def kappa_from_args(args: argparse.Namespace) -> float:
    """The --kappa given, or the default κ."""
    return DEFAULT_KAPPA if args.kappa is None else args.kappa


def params_from_args(args: argparse.Namespace) -> HerdingParams:
    omega = getattr(args, "omega", PAPER_EXAMPLE["omega"])
    return HerdingParams(k=args.k, omega=omega, R=args.R, k1=args.k1)


def given(args: argparse.Namespace, option: str) -> bool:
    """True if ``option`` (e.g. ``"--R"``) was typed on the command line (not left at its default)."""
    return option in getattr(args, "given_options", set())


def emit_json(obj: Any) -> None:
    """Exactly one strict JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")
