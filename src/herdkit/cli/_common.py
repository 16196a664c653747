"""Shared pieces of the command line: the parser, argument types, parameter options, JSON output."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
from pathlib import Path
from typing import Any, NoReturn

from ..model import FEEDBACKS, LAWS, Exponential, InversePower, Model, Pursuer, Repulsion, Saturated, load_model
from ..params import DEFAULT_KAPPA, PAPER_EXAMPLE, HerdingParams

__all__ = [
    "HerdkitParser",
    "real",
    "positive_real",
    "positive_int",
    "nonnegative_real",
    "integer",
    "add_law_arguments",
    "add_model_arguments",
    "add_kappa_argument",
    "given",
    "kappa_from_args",
    "params_from_args",
    "model_from_args",
    "law_from_args",
    "triple",
    "emit_json",
    "merge_negative_pairs",
    "point",
]


_NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$|^-inf(?:inity)?$", re.IGNORECASE)


class HerdkitParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one sentence on stderr and exit status 2.

    Options must be typed in full (no abbreviations): ``--rad`` is not ``--radius``.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        # a negative number in any notation is a value, not an option: ``--extent -1e3 1e3 -1e3 1e3``
        # (argparse's own pattern knows only -1 and -1.5)
        self._negative_number_matcher = _NEGATIVE_NUMBER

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


def law_default(law: type, name: str) -> Any:
    """The default of parameter ``name`` of the evader law class ``law`` (where it is defined: the law's dataclass)."""
    return next(f.default for f in dataclasses.fields(law) if f.name == name)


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
    add_model_arguments(parser)


SPEED_LIMIT_HELP = ("a speed limit V that only the pursuer's circling obeys: the radius keeps following "
                    "R e^(k1 (r0 - kappa)) unchanged and the circling slows to theta' = min(omega, "
                    "sqrt(max(V^2 - r_p'^2, 0))/r_p), so the pursuer is faster than V only while its radial rate "
                    "r_p' alone is")
"""What ``--speed-limit`` does (:class:`herdkit.model.Pursuer`'s ``speed_limit``), for every command that takes it."""


def add_model_arguments(parser: argparse.ArgumentParser, *, law_parameters: bool = True,
                        title: str = "model (defaults: the paper's: speed k/d^2, feedback from the initially farthest "
                                      "evader)") -> None:
    """--evader-law, --feedback, --repulsion, --model (and --p, --length, --v-max, --speed-limit unless
    ``law_parameters=False``: a sweep takes those as grids)."""
    m = parser.add_argument_group(title)
    m.add_argument("--evader-law", choices=tuple(name for name in LAWS if name != "custom"), default="inverse-power",
                   help="evader speed s(d): inverse-power k/d^p, exponential k exp(-d/length), saturated "
                        "v_max tanh(k/(v_max d^p)) (default inverse-power)")
    if law_parameters:
        p_power, p_saturated = law_default(InversePower, "p"), law_default(Saturated, "p")
        p_default = f"{p_power:g}" if p_power == p_saturated else f"{p_power:g} and {p_saturated:g}"
        m.add_argument("--p", type=positive_real, default=None,
                       help=f"exponent p of inverse-power and saturated (default {p_default})")
        m.add_argument("--length", type=positive_real, default=None,
                       help=f"decay length of exponential (default {law_default(Exponential, 'length'):g})")
        m.add_argument("--v-max", type=positive_real, default=None,
                       help=f"top speed of saturated (default {law_default(Saturated, 'v_max'):g})")
    m.add_argument("--feedback", choices=tuple(FEEDBACKS), default="initial-farthest",
                   help="the pursuer's radius follows the evader farthest at t = 0 (the paper) or the one farthest now "
                        "(default initial-farthest)")
    if law_parameters:
        m.add_argument("--speed-limit", type=positive_real, default=None, metavar="V", help=SPEED_LIMIT_HELP + " (default none)")
    m.add_argument("--repulsion", type=triple, default=None, metavar="K_E,Q,CUTOFF",
                   help="evaders repel each other with speed k_e (1/d^q - 1/cutoff^q) within cutoff (default none)")
    m.add_argument("--model", type=Path, default=None, metavar="FILE.toml",
                   help="the model from a TOML file ([evader], [pursuer], [repulsion]; a custom law as "
                        "law = \"custom\", function = \"module:function\", params = [...]); replaces the options above")


def add_kappa_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """--kappa, default :data:`herdkit.params.DEFAULT_KAPPA` where the command needs one (resolved by :func:`kappa_from_args`)."""
    parser.add_argument("--kappa", type=positive_real, default=None, help=f"{help} (default {DEFAULT_KAPPA:g})")


def kappa_from_args(args: argparse.Namespace) -> float:
    """The --kappa given, or the default κ."""
    return DEFAULT_KAPPA if args.kappa is None else args.kappa


def params_from_args(args: argparse.Namespace) -> HerdingParams:
    """The paper's parameters from the law options (see :func:`model_from_args` for any model)."""
    omega = getattr(args, "omega", PAPER_EXAMPLE["omega"])
    return HerdingParams(k=args.k, omega=omega, R=args.R, k1=args.k1)


_MODEL_OPTIONS = ("--k", "--omega", "--R", "--k1", "--evader-law", "--p", "--length", "--v-max", "--feedback",
                  "--speed-limit", "--repulsion")


def law_from_args(args: argparse.Namespace, *, any_model: bool = True) -> HerdingParams | Model:
    """:func:`model_from_args`, as the paper's HerdingParams when it is the paper's model.

    ``any_model=False``: the command's analysis takes the paper's model only; another
    model is refused in one sentence naming the option that asked for it.
    """
    model = model_from_args(args)
    if model.is_paper:
        return model.params
    if not any_model:
        asked = next((o for o in _MODEL_OPTIONS[4:] + ("--model",) if given(args, o)), "--model")
        raise ValueError(
            f"`herdkit {args.command}` computes the paper's model only (speed k/d^2, feedback from the initially "
            f"farthest evader, no speed limit or repulsion); drop `{asked}` or use herdkit simulate."
        )
    return model


def model_from_args(args: argparse.Namespace) -> Model:
    """The model the options describe: --model FILE, or the law options (the paper's model by default).

    Returns the paper's model exactly when nothing but --k --omega --R --k1 was given, so
    the paper's closed forms and fast paths apply.
    """
    if args.model is not None:
        clash = [o for o in _MODEL_OPTIONS if given(args, o)]
        if clash:
            raise ValueError(f"`--model` gives the whole model; drop `{clash[0]}` (or drop --model).")
        return load_model(args.model)
    law = args.evader_law
    takes = {"inverse-power": ("--p",), "exponential": ("--length",), "saturated": ("--p", "--v-max")}[law]
    for option, value in (("--p", args.p), ("--length", args.length), ("--v-max", args.v_max)):
        if value is not None and option not in takes:
            raise ValueError(f"`{option}` does not apply to --evader-law {law}; it takes {', '.join(takes)}.")
    # the options given; the law's own defaults for the rest
    chosen = {name: value for name, value in (("p", args.p), ("length", args.length), ("v_max", args.v_max))
              if value is not None}
    evader = {"inverse-power": InversePower, "exponential": Exponential, "saturated": Saturated}[law](k=args.k, **chosen)
    omega = getattr(args, "omega", PAPER_EXAMPLE["omega"])
    pursuer = Pursuer(R=args.R, omega=omega, k1=args.k1, feedback=args.feedback, speed_limit=args.speed_limit)
    repulsion = None if args.repulsion is None else Repulsion(*args.repulsion)
    return Model(evader, pursuer, repulsion)


def triple(text: str) -> tuple[float, float, float]:
    """``K_E,Q,CUTOFF``: three positive finite numbers."""
    parts = text.split(",")
    try:
        vals = tuple(real(x) for x in parts)
    except argparse.ArgumentTypeError:
        vals = ()
    if len(vals) != 3 or not all(v > 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected K_E,Q,CUTOFF with three positive numbers, got {text!r}")
    return vals  # type: ignore[return-value]


def given(args: argparse.Namespace, option: str) -> bool:
    """True if ``option`` (e.g. ``"--R"``) was typed on the command line (not left at its default)."""
    return option in getattr(args, "given_options", set())


def emit_json(obj: Any) -> None:
    """Exactly one strict JSON object on stdout."""
    sys.stdout.write(json.dumps(obj, allow_nan=False) + "\n")
