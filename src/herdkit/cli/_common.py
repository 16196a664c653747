"""Shared pieces of the command line: the parser, argument types, parameter options, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from typing import Any, NoReturn

from ..params import HerdingParams

__all__ = [
    "HerdkitParser",
    "real",
    "positive_real",
    "positive_int",
    "add_law_arguments",
    "params_from_args",
    "emit_json",
    "merge_negative_pairs",
    "point",
]


class HerdkitParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one sentence on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        msg = message[0].upper() + message[1:] if message else message
        if not msg.endswith("."):
            msg += "."
        self.exit(2, f"{self.prog}: error: {msg}\n")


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


def add_law_arguments(parser: argparse.ArgumentParser, *, defaults: dict[str, float] | None = None) -> None:
    """--k --omega --R [--k1]; required unless ``defaults`` gives them."""
    d = defaults or {}
    g = parser.add_argument_group("pursuit law")
    for name, help_ in (
        ("k", "repulsion strength k > 0 (evader speed k/d^2)"),
        ("omega", "pursuer angular velocity omega > 0"),
        ("R", "initial pursuer radius R > 0"),
    ):
        if name in d:
            g.add_argument(f"--{name}", type=positive_real, default=d[name], help=f"{help_} (default {d[name]:g})")
        else:
            g.add_argument(f"--{name}", type=positive_real, required=True, help=help_)
    k1 = d.get("k1", 0.0)
    g.add_argument(
        "--k1", type=real, default=k1, help=f"spiral feedback gain k1 >= 0; 0 is the circle law (default {k1:g})"
    )


def params_from_args(args: argparse.Namespace) -> HerdingParams:
    return HerdingParams(k=args.k, omega=args.omega, R=args.R, k1=args.k1)


def emit_json(obj: Any) -> None:
    """Exactly one strict JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")
