"""Fuzz the whole command line: every option of every command, with odd values.

The contract of ``herdkit <command>`` checked here, for any argv:

* the run ends within a time bound with exit status 0, 1 or 2;
* nothing escapes :func:`herdkit.cli.main` (no traceback), and stderr carries no
  internal Python message (``OverflowError``, ``math range error``, ``not numpy.bool``,
  ``NoneType``, a ``RuntimeWarning`` ...);
* bad input is exit status 2 with one sentence on one line of stderr that names an
  option of the command (``--grid``, not the library's ``grid``) or its usage, and no
  progress bar is drawn before it.

The options are discovered from :func:`herdkit.cli.build_parser`, so a new option is
fuzzed without editing this file. What cannot be discovered is listed in
``EXTRA_NUMERIC``; every command needs a cheap base invocation in ``BASES`` (the test
``test_every_command_has_a_working_base`` says when one is missing or broken).

Runs are in process (fast) under a SIGALRM bound per run (``HERDKIT_FUZZ_BOUND``
seconds, default 20). A run stuck in compiled code, where the alarm cannot interrupt
it, stops the whole test session after a grace period, naming the argv. Each pass
collects every problem and reports them all in one assertion message, grouped by
defect class. ``HERDKIT_FUZZ_REPORT=path.json`` also writes them as JSON.
"""

from __future__ import annotations

import argparse
import contextlib
import faulthandler
import io
import itertools
import json
import math
import os
import re
import shlex
import shutil
import signal
import sys
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from herdkit.cli import COMMANDS, build_parser, main
from herdkit.cli._common import merge_negative_pairs

# ----------------------------------------------------------------------------- knobs

BOUND = float(os.environ.get("HERDKIT_FUZZ_BOUND", "20"))
"""Seconds one run may take on an idle machine: a cheap run passes on a loaded 2-core machine. The bound
grows with the load beyond the cores (:func:`load_factor`): the test looks for hangs, not for speed."""


def load_factor() -> float:
    """max(1, one-minute load average / cores): how much slower than idle the machine runs now."""
    try:
        return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    except OSError:  # pragma: no cover - no load average on this platform
        return 1.0

GRACE = 60.0
"""Extra seconds for a run that does not answer the alarm (stuck in compiled code) before the session stops."""
WARM_BOUND = 900.0
"""The first run of each base compiles the engine when Numba's cache is cold (about a minute)."""
MAX_EXAMPLES = int(os.environ.get("HERDKIT_FUZZ_EXAMPLES", "300"))
MEMORY_GB = float(os.environ.get("HERDKIT_FUZZ_MEMORY_GB", "6"))
"""Address-space cap (GiB above the current size) while fuzzing: a huge allocation is a MemoryError, not the OOM killer."""
REPORT = os.environ.get("HERDKIT_FUZZ_REPORT")

ODD = ["0", "-1", "1e-300", "-1e-300", "1e300", "-1e300", "nan", "inf", "-inf", "abc", "1,2", "", "1e-5", "3.5",
       str(10**9)]
"""Odd values for every numeric option."""

GRID_ODD = ["1,2", "2,1", "1,1", "1:5:3", "5:1:3", "1:5:0", "1:5:-1", "1:1:1", "1:2:1", "1:2", "1::2", "1:2:3.5",
            "nan:1:2", "1:inf:2", "0:1:2", "-1:1:3", "1,,2", ",", "1,nan", "1e300,1e-300", "1e-300:1e300:2",
            "1:2:1000000000"]
"""Extra odd values for options that take a text grid (a value, a comma list or START:STOP:N)."""

TEXT_ODD = ["", " ", "abc", ",", "-", "nan", "1", "\u00e9\u00e8", "x" * 2000]
"""Odd values for free-text options (a method name, figure names, a scheduler address)."""

EXTRA_NUMERIC: dict[tuple[str, str], str] = {}
"""(command, option) -> shape ("scalar", "pair", "grid" or "list") for numeric options discovery misses.

Discovery finds an option numeric when its ``type`` converts "1", "0.5", "1,2" or
"1:2:3" to numbers, or, untyped, when its default reads as a number (the sweep grids).
"""

BASES: dict[str, list[list[str]]] = {
    # each: a cheap invocation that exits 0 fast; "{fresh}" is a new path in the test's folder, "{figure}" a
    # quick figure of herdkit.paper.FIGURES.
    # --no-progress is added where the command has it (and dropped for the progress-bar rerun).
    # A run's work is bounded by its step budget; the simulating bases give one that fits the time bound
    # (the default budget of 10^6 steps is minutes of work, with a progress bar).
    "simulate": [["--t-final", "1", "--samples", "11", "--max-steps", "20000"],
                 ["--random", "3", "--t-final", "1", "--samples", "11", "--max-steps", "20000"]],
    "equilibrium": [[], ["--k1", "0"]],
    "design": [["--radius", "0.5"],
               ["--radius", "0.5", "--evader", "0.5,0", "--t-final", "1", "--max-steps", "20000"],
               ["--radius", "0.5", "--k1", "0", "--rate", "0.1"]],
    "basin": [["--grid", "4", "--t-final", "1"],
              ["--grid", "4", "--t-final", "1", "--k1", "0", "--case", "circle"],
              ["--grid", "4", "--t-final", "1", "--store", "{fresh}", "--tile", "2"]],
    "roa": [["--method", "manifold", "--k1", "0", "--omega", "1"],
            ["--method", "grid", "--grid", "4", "--t-final", "1"],
            []],
    "sweep": [["--omega", "1,2", "--k1", "0"],
              ["--omega", "1,2", "--basin-grid", "3", "--t-final", "1"]],
    "reproduce": [["--out", "{fresh}", "--only", "{figure}", "--quick"]],
    "run": [[str(Path(__file__).resolve().parents[1] / "examples" / "fig5.toml"), "--out", "{fresh}"]],
    "study": [["robustness", "--noise", "0,0.05", "--runs", "2", "--t-final", "5", "--dt", "0.05", "--no-shock",
               "--no-progress"]],
    "certify": [["--k1", "0", "--omega", "1"]],
    # --check builds the page once (every view computed) and serves nothing, so the fuzz never blocks on a server
    "explore": [["--check", "--grid", "8", "--t-final", "5", "--evaders", "2"]],
}

INTERNAL = [
    (r"\b(?:Overflow|Memory|ZeroDivision|Key|Index|Attribute|FloatingPoint|Recursion|UnicodeDecode|UnicodeEncode|"
     r"Name|NotImplemented|Assertion|Runtime|System|Type|Value|OS|FileNotFound|IsADirectory|NotADirectory|"
     r"Permission|LinAlg|Typing|Lowering)Error\b"),
    r"\bBadZipFile\b", r"\bStopIteration\b", r"\bnumba\b", r"\bTraceback\b",
    r"not numpy\.bool", r"math range error", r"object of type", r"unsupported operand", r"NoneType",
    r"internal error", r"this is a bug", r"invalid literal for", r"could not convert string", r"division by zero",
    r"has no attribute", r"is not subscriptable", r"positional argument", r"unexpected keyword",
    r"not supported between instances", r"encountered in", r"numpy\.(?:float|int)\d+", r"np\.(?:float|int)\d+\(",
    r"\[Errno", r"(?i:array must not contain infs)", r"Warning:", r"codec can't (?:de|en)code",
    r"Numerical result out of range", r"returned a result with an exception set",
]
"""Patterns of internal Python messages that must never reach the user."""
_INTERNAL = re.compile("|".join(f"(?:{p})" for p in INTERNAL))

UNCAUGHT = "uncaught exception (main's catch-all: 'internal error', exit 1)"
_CATCH_ALL = re.compile(r"internal error \((.*?)\); this is a bug")
_BAR = re.compile(r"\d+%\||\|\s*[\d.]+[kMG]?/[\d.]+[kMG]?\s*\[|\[\d\d:\d\d<")
_OPTION = re.compile(r"(?<![\w-])--[A-Za-z0-9][\w-]*")
_BACKTICKED = re.compile(r"`([A-Za-z_][A-Za-z0-9_]*)`")
_SNAKE = re.compile(r"(?<![\w`.'\"/-])([a-z][a-z0-9]*_[a-z0-9_]+)\b(?![(/'\"]|\.\w)")
"""A snake_case name outside backticks, quotes, paths and dotted API names (``herdkit.engine.simulate_flock``),
and not math notation (``r_i(0)``)."""
_QUOTED = re.compile(r"'[^'\s]*'|\"[^\"\s]*\"")
_SENTENCE_BREAK = re.compile(r"(?<=[.!?])\s+(?=[A-Z])")
_PREFIX = re.compile(r"^(?:herdkit(?: [\w-]+)?|usage): ?(?:error: )?")
SHOWN_BY_DEFAULT_EXCLUDES = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)

# ----------------------------------------------------------------------------- discovery


@dataclass(frozen=True)
class Option:
    command: str
    flag: str  # the long option string, e.g. "--t-final"
    dest: str
    kind: str  # "numeric", "path" or "text"
    shape: str = "scalar"  # numeric: "scalar", "pair" (X,Y), "grid" (text grid) or "list" (nargs=N)
    nargs: int = 1
    metavar: str = ""
    append: bool = False


def command_parsers(parser: argparse.ArgumentParser | None = None) -> dict[str, argparse.ArgumentParser]:
    parser = parser or build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("herdkit's parser has no subcommands")


def _numbers(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    try:
        import numpy as np

        if isinstance(value, (np.integer, np.floating)):
            return True
        if isinstance(value, np.ndarray):
            return value.dtype.kind in "iuf" and value.size > 0
    except ImportError:  # pragma: no cover
        pass
    return isinstance(value, (tuple, list)) and len(value) > 0 and all(_numbers(v) for v in value)


def _reads_as_numbers(text: str) -> bool:
    num = r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*"
    return bool(re.fullmatch(rf"{num}(?:,{num})*|{num}:{num}:\s*\d+\s*", text))


def classify(command: str, action: argparse.Action) -> Option | None:
    longs = [o for o in action.option_strings if o.startswith("--")]
    if not longs or action.nargs == 0 or isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
        return None  # positional, flag, --help, --version
    if action.choices is not None:
        return None  # an enumeration: argparse checks it
    flag = longs[0]
    nargs = action.nargs if isinstance(action.nargs, int) else (2 if action.nargs in ("+", "*") else 1)
    metavar = action.metavar if isinstance(action.metavar, str) else " ".join(action.metavar or ())
    common = {"command": command, "flag": flag, "dest": action.dest, "nargs": nargs, "metavar": metavar,
              "append": isinstance(action, argparse._AppendAction)}
    if (command, flag) in EXTRA_NUMERIC:
        return Option(kind="numeric", shape=EXTRA_NUMERIC[command, flag], **common)
    conv = action.type
    if isinstance(conv, argparse.FileType):
        return Option(kind="path", **common)
    if conv is not None and conv is not str:
        for probe in ("1", "0.5", "2", "1,2", "0.5,0.5", "1:2:3"):
            try:
                value = conv(probe)
            except Exception:  # noqa: BLE001, S112 - any refusal just means "not this probe"
                continue
            if isinstance(value, os.PathLike):
                return Option(kind="path", **common)
            if _numbers(value):
                if nargs > 1:
                    shape = "list"
                elif isinstance(value, (tuple, list)) and len(value) == 2 and "," in probe:
                    shape = "pair"
                elif isinstance(value, (tuple, list)) or hasattr(value, "shape"):
                    shape = "grid"
                else:
                    shape = "scalar"
                return Option(kind="numeric", shape=shape, **common)
        return Option(kind="text", **common)
    default = action.default
    if isinstance(default, str) and _reads_as_numbers(default):
        return Option(kind="numeric", shape="grid", **common)
    if _numbers(default):
        return Option(kind="numeric", shape="list" if nargs > 1 else "scalar", **common)
    return Option(kind="text", **common)


def discover() -> dict[str, list[Option]]:
    out: dict[str, list[Option]] = {}
    for command, parser in command_parsers().items():
        opts = [classify(command, a) for a in parser._actions]
        out[command] = [o for o in opts if o is not None]
    return out


OPTIONS = discover()
OPTION_STRINGS = {c: {s for a in p._actions for s in a.option_strings} for c, p in command_parsers().items()}
DESTS = {c: {a.dest for a in p._actions} for c, p in command_parsers().items()}
HELP_WORDS = {c: set(re.findall(r"[A-Za-z][A-Za-z0-9]*_[A-Za-z0-9_]+", p.format_help())) for c, p in command_parsers().items()}
"""snake_case words the command's --help shows (figure names such as cos_sin2): user-facing, not internal."""
HAS_NO_PROGRESS = {c for c, s in OPTION_STRINGS.items() if "--no-progress" in s}


def numeric_options(command: str) -> list[Option]:
    return [o for o in OPTIONS.get(command, []) if o.kind == "numeric"]


# ----------------------------------------------------------------------------- values


@dataclass(frozen=True)
class Case:
    option: str
    label: str  # the odd value, as shown in the report
    tokens: tuple[str, ...]  # what goes after the base on the command line


def _join(flag: str, value: str) -> tuple[str, ...]:
    return (f"{flag}={value}",)


def numeric_cases(opt: Option) -> list[Case]:
    f = opt.flag
    cases = [Case(f, v, _join(f, v)) for v in ODD]
    if opt.shape == "list":
        n = opt.nargs
        def tile(*vals):
            return [vals[i % len(vals)] for i in range(n)]
        lists = {f"{v} x{n}": [v] * n for v in ODD}
        lists.update({
            "ascending": tile("-1", "1"), "descending": tile("1", "-1"), "zeros": ["0"] * n,
            "huge": tile("-1e300", "1e300"), "tiny": tile("0", "1e-300"), "nan first": ["nan"] + tile("-1", "1")[1:],
            "infinite": tile("-inf", "inf"), "subnormal": tile("0", "5e-324"),
            f"{n - 1} values": tile("-1", "1")[:-1], f"{n + 1} values": tile("-1", "1") + ["1"],
        })
        cases += [Case(f, k, (f, *v)) for k, v in lists.items()]
    elif opt.shape == "pair":
        cases += [Case(f, f"{v},0", _join(f, f"{v},0")) for v in ODD]
        cases += [Case(f, f"0,{v}", _join(f, f"0,{v}")) for v in ODD]
        cases += [Case(f, v, _join(f, v)) for v in ("0,0", "1,2,3", ",", "1,", ",1", " 1 , 0 ", "1;0", "5e-324,0")]
        cases += [Case(f, f"{v} (separate token)", (f, v)) for v in ("-1,0", "-1e300,0", "-nan,0", "-0,0")]
        if opt.append:
            cases += [Case(f, "1,0 twice", (f"{f}=1,0", f"{f}=1,0")),
                      Case(f, "1,0 and 1,1e-12", (f"{f}=1,0", f"{f}=1,1e-12")),
                      Case(f, "200 evaders", tuple(f"{f}={0.5 * math.cos(i)},{0.5 * math.sin(i)}" for i in range(200)))]
    elif opt.shape == "grid":
        cases += [Case(f, v, _join(f, v)) for v in GRID_ODD]
    seen: set[tuple[str, ...]] = set()
    return [c for c in cases if not (c.tokens in seen or seen.add(c.tokens))]


def _suffix(opt: Option) -> str | None:
    m = re.search(r"F(\.[A-Za-z0-9]+)", opt.metavar)
    return m.group(1) if m else None


def path_cases(opt: Option, work: Path) -> list[Case]:
    """Odd paths for a Path option, made fresh under ``work`` (a new folder for each case)."""
    f = opt.flag
    suffix = _suffix(opt) or ""
    base = work / f"paths-{opt.command}-{opt.dest}"
    base.mkdir(parents=True, exist_ok=True)
    made = itertools.count()

    def fresh() -> Path:
        d = base / f"c{next(made)}"
        d.mkdir()
        return d

    cases: list[Case] = []

    def add(label: str, path) -> None:
        cases.append(Case(f, label, _join(f, str(path))))

    add("missing parent folder", fresh() / "no" / "such" / f"f{suffix}")
    d = fresh(); (d / "something").write_text("x\n"); add("existing non-empty folder", d)
    add("existing empty folder", fresh())
    add("empty string", "")
    if suffix:
        add("wrong suffix", fresh() / "f.txt")
        add("suffix only", fresh() / suffix)
        add("upper-case suffix", fresh() / f"f{suffix.upper()}")
    d = fresh(); (d / f"f{suffix}").write_text("x,y\nnan,abc\n1,2,3\n"); add("existing text garbage file", d / f"f{suffix}")
    d = fresh(); (d / f"f{suffix}").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00garbage"); add("existing binary garbage file", d / f"f{suffix}")
    d = fresh(); (d / f"f{suffix}").write_bytes(b""); add("existing empty file", d / f"f{suffix}")
    d = fresh(); (d / "afile").write_text("x\n"); add("a file as the parent folder", d / "afile" / f"f{suffix}")
    add("name too long", fresh() / ("x" * 300 + suffix))
    add("missing file", fresh() / f"missing{suffix}")
    if not suffix:
        d = fresh(); (d / "manifest.json").write_text("{not json"); add("folder with a garbage manifest.json", d)
        d = fresh(); (d / "manifest.json").write_text(json.dumps({"format": "herdkit-store", "kind": "x", "n_chunks": "many"}))
        add("folder with a foreign manifest.json", d)
    return cases


def text_cases(opt: Option) -> list[Case]:
    return [Case(opt.flag, v if len(v) < 20 else f"{v[:5]}...({len(v)} chars)", _join(opt.flag, v)) for v in TEXT_ODD]


# ----------------------------------------------------------------------------- running


class RunTimeout(BaseException):
    """The per-run alarm (a BaseException, so no ``except Exception`` in herdkit swallows it)."""


@dataclass
class Outcome:
    argv: list[str]
    code: int | None = None
    out: str = ""
    err: str = ""
    seconds: float = 0.0
    timed_out: bool = False
    exc: str | None = None  # "Type: message"
    where: str | None = None  # innermost frame file:line (and innermost herdkit frame)
    warnings: list[str] = field(default_factory=list)
    bound: float = BOUND  # the time bound the run had (BOUND scaled by the load)


_CONFIG = None  # pytest config, to lift output capture when the watchdog stops the session
_counter = itertools.count()


def _short(filename: str) -> str:
    for marker in ("/src/", "/site-packages/", "/lib/python"):
        if marker in filename:
            return filename.split(marker, 1)[1]
    return filename


def _stuck(argv: list[str], bound: float) -> None:  # pragma: no cover - only when a run ignores the alarm
    capman = _CONFIG.pluginmanager.getplugin("capturemanager") if _CONFIG is not None else None
    with contextlib.suppress(Exception):
        capman.suspend_global_capture(in_=True)
    sys.__stderr__.write(
        f"\n\ntest_cli_fuzz: HANG: herdkit {shlex.join(argv)} did not return {bound + GRACE:g} s after it started and "
        f"ignored the {bound:g} s alarm (stuck in compiled code?); stopping the test session. Stacks:\n")
    faulthandler.dump_traceback(file=sys.__stderr__, all_threads=True)
    sys.__stderr__.flush()
    os._exit(70)


def run(argv: list[str], bound: float = BOUND) -> Outcome:
    """``main(argv)`` in process, its output captured, under a hard time bound."""
    res = Outcome(list(argv))
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        stack = traceback.extract_stack(frame)
        ours = [fr for fr in stack if "/herdkit/" in fr.filename] or stack
        res.where = f"{_short(ours[-1].filename)}:{ours[-1].lineno}" if ours else None
        raise RunTimeout()

    bound = bound * load_factor()
    res.bound = bound
    watchdog = threading.Timer(bound + GRACE, _stuck, args=(list(argv), bound))
    watchdog.daemon = True
    previous = signal.signal(signal.SIGALRM, alarm)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.resetwarnings()
            warnings.simplefilter("always")
            try:
                watchdog.start()
                signal.setitimer(signal.ITIMER_REAL, bound)
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                    res.code = main(list(argv))
                signal.setitimer(signal.ITIMER_REAL, 0)
            except RunTimeout:
                res.timed_out = True
            except BaseException as exc:  # everything that escapes main() is a finding
                signal.setitimer(signal.ITIMER_REAL, 0)
                if isinstance(exc, KeyboardInterrupt) and not isinstance(exc, RunTimeout):
                    raise
                res.exc = f"{type(exc).__name__}: {exc}"[:300]
                frames = traceback.extract_tb(exc.__traceback__)
                if frames:
                    last = frames[-1]
                    res.where = f"{_short(last.filename)}:{last.lineno}"
                    ours = [fr for fr in frames if "/herdkit/" in fr.filename]
                    if ours and ours[-1] is not last:
                        res.where += f" (last herdkit frame {_short(ours[-1].filename)}:{ours[-1].lineno})"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        watchdog.cancel()
        res.seconds = time.perf_counter() - t0
    res.out, res.err = out.getvalue(), err.getvalue()
    for w in caught:
        text = f"{w.category.__name__}: {str(w.message)[:150]} ({_short(w.filename)}:{w.lineno})"
        if not issubclass(w.category, SHOWN_BY_DEFAULT_EXCLUDES) and text not in res.warnings:
            res.warnings.append(text)
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")
    return res


def raise_site(argv: list[str]) -> str:
    """Where the exception behind an 'internal error' was raised: the run again with HERDKIT_DEBUG=1 (main re-raises)."""
    before = os.environ.get("HERDKIT_DEBUG")
    os.environ["HERDKIT_DEBUG"] = "1"
    try:
        o = run(argv)
    finally:
        if before is None:
            del os.environ["HERDKIT_DEBUG"]
        else:
            os.environ["HERDKIT_DEBUG"] = before
    return o.where if o.exc else "? (not re-raised with HERDKIT_DEBUG=1)"


def strip_bar(err: str) -> tuple[str, bool]:
    """stderr without tqdm's bar segments, and whether a bar was drawn."""
    if "\r" not in err and not _BAR.search(err):
        return err, False
    kept = [seg for seg in err.split("\r") if seg.strip() and not _BAR.search(seg)]
    return "".join(kept), True


def problems(o: Outcome, command: str, bound: float = BOUND) -> list[tuple[str, str]]:
    """The contract violations of one run: (defect class, detail)."""
    found: list[tuple[str, str]] = []
    if o.timed_out:
        found.append(("hang / over the time bound", f"no exit within {o.bound:.3g} s (the alarm found it at {o.where})"))
        return found
    if o.exc is not None:
        found.append(("traceback (exception escaped main)", f"{o.exc} at {o.where}"))
        return found
    if o.code not in (0, 1, 2):
        found.append(("exit status outside {0,1,2}", f"exit {o.code}: {o.err.strip()[:200]!r}"))
    text, bar = strip_bar(o.err)
    for stream, name in ((text, "stderr"), (o.out, "stdout")):
        if "Traceback (most recent call last)" in stream:
            found.append(("traceback (printed)", f"{name}: {stream.strip()[-200:]!r}"))
    m = _INTERNAL.search(text)
    if m and _CATCH_ALL.search(text):
        found.append((UNCAUGHT, _CATCH_ALL.search(text).group(1)[:200]))
    elif m:
        found.append(("internal message on stderr", f"{m.group(0)!r} in {text.strip()[:300]!r}"))
    for w in o.warnings:
        found.append(("Python warning (printed on stderr by the console script)", w))
    if o.code == 2:
        if bar:
            found.append(("progress bar before an error", repr(o.err[-200:])))
        body = text.strip()
        if not body:
            found.append(("exit 2 with nothing on stderr", ""))
            return found
        lines = body.splitlines()
        if len(lines) > 1:
            found.append(("multiline error / more than one sentence", f"{len(lines)} lines: {body[:300]!r}"))
        elif len(_SENTENCE_BREAK.split(_PREFIX.sub("", body))) > 1:
            found.append(("multiline error / more than one sentence",
                          f"{len(_SENTENCE_BREAK.split(_PREFIX.sub('', body)))} sentences: {body[:300]!r}"))
        names_option = any(s in OPTION_STRINGS[command] for s in _OPTION.findall(body)) or "usage" in body.lower()
        snake = _SNAKE.findall(_QUOTED.sub("''", body))
        leaked = [n for n in _BACKTICKED.findall(body)] + [
            n for n in snake if n in DESTS[command] or n.replace("_", "-") in {s[2:] for s in OPTION_STRINGS[command]}]
        internal_names = sorted({n for n in snake if n not in leaked and n not in HELP_WORDS[command]})
        if internal_names and not any(c == "internal message on stderr" for c, _ in found):
            found.append(("internal message on stderr", f"internal name(s) {', '.join(internal_names)}: {body[:300]!r}"))
        if leaked:
            found.append(("library argument name instead of the option", f"{', '.join(sorted(set(leaked)))}: {body[:300]!r}"))
        elif not names_option:
            found.append(("exit 2 without naming an option", repr(body[:300])))
    return found


# ----------------------------------------------------------------------------- bookkeeping


@dataclass
class Finding:
    cls: str
    command: str
    option: str
    value: str
    argv: list[str]
    detail: str
    seconds: float


@dataclass
class Ledger:
    findings: list[Finding] = field(default_factory=list)
    info: dict[str, list[dict]] = field(default_factory=dict)
    runs: int = 0
    seconds: float = 0.0
    slowest: list[tuple[float, str]] = field(default_factory=list)

    def record(self, o: Outcome, command: str, option: str, value: str, fuzzed: tuple[str, ...] = ()) -> Outcome:
        self.runs += 1
        self.seconds += o.seconds
        self.slowest = sorted([*self.slowest, (round(o.seconds, 2), shlex.join(o.argv))], reverse=True)[:8]
        for cls, detail in problems(o, command):
            if cls == UNCAUGHT:
                detail += f" raised at {raise_site(o.argv)}"
            self.findings.append(Finding(cls, command, option, value, o.argv, detail, round(o.seconds, 2)))
        if o.code == 1 and not o.timed_out:
            self.note("exit 1 (not a finding by itself)", o, command, option, value)
        if o.code == 2 and fuzzed:
            named = set(_OPTION.findall(strip_bar(o.err)[0]))
            if named and not named & set(fuzzed):
                self.note("exit 2 naming another option than the fuzzed one (not a finding by itself)", o, command,
                          option, value)
        return o

    def note(self, what: str, o: Outcome, command: str, option: str, value: str) -> None:
        self.info.setdefault(what, []).append({"command": command, "option": option, "value": value,
                                               "argv": o.argv, "stderr": strip_bar(o.err)[0].strip()[:300]})

    def report(self, title: str) -> str:
        by: dict[str, list[Finding]] = {}
        for fnd in self.findings:
            by.setdefault(fnd.cls, []).append(fnd)
        lines = [f"{title}: {len(self.findings)} problem(s) in {self.runs} runs ({self.seconds:.0f} s of runs)"]
        for cls, items in sorted(by.items(), key=lambda kv: -len(kv[1])):
            lines.append(f"\n== {cls}: {len(items)}; e.g. herdkit {shlex.join(items[0].argv)}")
            for fnd in items:
                lines.append(f"   {fnd.command} {fnd.option} = {fnd.value!r}  [{fnd.detail[:220]}]")
        return "\n".join(lines)

    def dump(self, name: str) -> None:
        if not REPORT:
            return
        path = Path(REPORT)
        data = json.loads(path.read_text()) if path.exists() else {}
        data[name] = {"runs": self.runs, "seconds": round(self.seconds, 1), "slowest": self.slowest,
                      "findings": [f.__dict__ for f in self.findings], "info": self.info}
        path.write_text(json.dumps(data, indent=1))


CHEAP_FIGURES = ("fig5", "fig4")
"""Quick figures for the reproduce base, if they exist; else the first of herdkit.paper.FIGURES."""


def _figure() -> str:
    from herdkit.paper import FIGURES

    return next((f for f in CHEAP_FIGURES if f in FIGURES), next(iter(FIGURES)))


def base_argv(command: str, index: int, work: Path, *, progress: bool = False) -> list[str]:
    toks = [t.replace("{fresh}", str(work / f"fresh-{next(_counter)}")) for t in BASES[command][index]]
    toks = [_figure() if t == "{figure}" else t for t in toks]
    if command in HAS_NO_PROGRESS and not progress:
        toks.append("--no-progress")
    return [command, *toks]


_PARSER = build_parser()


def parses(argv: list[str]) -> bool:
    """True if argparse accepts ``argv`` (so the value reaches the command)."""
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            _PARSER.parse_args(merge_negative_pairs(list(argv)))
        except SystemExit:
            return False
    return True


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def warm(tmp_path_factory, pytestconfig):
    """Compile the engine (Numba cache) with a generous bound; cap the address space; report each base."""
    import resource

    global _CONFIG
    _CONFIG = pytestconfig
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    try:
        size = int(Path("/proc/self/status").read_text().split("VmSize:")[1].split()[0]) * 1024
    except (OSError, IndexError, ValueError):  # pragma: no cover - not Linux
        size = None
    capped = False
    if size is not None and MEMORY_GB > 0:
        cap = size + int(MEMORY_GB * 1024**3)
        if soft == resource.RLIM_INFINITY or soft > cap:
            resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
            capped = True
    work = tmp_path_factory.mktemp("warm")
    cwd = os.getcwd()
    os.chdir(work)
    status: dict[tuple[str, int], Outcome] = {}
    try:
        for command in COMMANDS:
            for i in range(len(BASES.get(command, []))):
                run(base_argv(command, i, work), bound=WARM_BOUND)  # compile
                status[command, i] = run(base_argv(command, i, work))  # and time it warm
        yield status
    finally:
        os.chdir(cwd)
        if capped:
            resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _working_bases(warm, command: str) -> list[int]:
    return [i for i in range(len(BASES.get(command, []))) if warm[command, i].code == 0 and not problems(warm[command, i], command)]


# ----------------------------------------------------------------------------- tests


def test_discovery_finds_the_known_numeric_options():
    """Guards the discovery itself: these must be numeric, of these shapes."""
    shapes = {(o.command, o.flag): o.shape for c in OPTIONS for o in numeric_options(c)}
    expected = {("basin", "--grid"): "scalar", ("basin", "--extent"): "list", ("sweep", "--omega"): "grid",
                ("simulate", "--evader"): "pair", ("simulate", "--t-final"): "scalar", ("roa", "--sweep"): "scalar"}
    for key, shape in expected.items():
        if key[1] in OPTION_STRINGS.get(key[0], ()):
            assert shapes.get(key) == shape, f"{key}: discovered {shapes.get(key)}, expected {shape}"
    kinds = {(o.command, o.flag): o.kind for c in OPTIONS for o in OPTIONS[c]}
    assert kinds.get(("reproduce", "--out")) == "path" and kinds.get(("simulate", "--method")) == "text"


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_a_working_base(command, warm):
    assert BASES.get(command), f"add a cheap base invocation for `herdkit {command}` to BASES in {__file__}"
    bad = []
    for i in range(len(BASES[command])):
        o = warm[command, i]
        if o.code != 0 or problems(o, command) or o.seconds > BOUND / 4:
            bad.append(f"herdkit {shlex.join(o.argv)}: exit {o.code} in {o.seconds:.2f} s, {problems(o, command)}, "
                       f"stderr {strip_bar(o.err)[0].strip()[:300]!r}")
    assert not bad, "base invocation(s) no longer succeed quickly (fix BASES):\n" + "\n".join(bad)


WITH_NUMERIC = [c for c in COMMANDS if numeric_options(c)]
"""Commands with numeric options (reproduce has none: its options are fuzzed by test_other_options_with_odd_values)."""
WITH_PATH_OR_TEXT = [c for c in COMMANDS if any(o.kind in ("path", "text") for o in OPTIONS.get(c, []))]


@pytest.mark.parametrize("command", WITH_NUMERIC)
def test_numeric_options_with_odd_values(command, warm, tmp_path, monkeypatch):
    """Every numeric option of ``command`` with every odd value, under each base invocation."""
    monkeypatch.chdir(tmp_path)
    opts = numeric_options(command)
    bases = _working_bases(warm, command)
    if not bases:
        pytest.fail(f"no working base invocation for {command}; see test_every_command_has_a_working_base")
    ledger = Ledger()
    for opt in opts:
        for case in numeric_cases(opt):
            for n, i in enumerate(bases):
                argv = base_argv(command, i, tmp_path) + list(case.tokens)
                if n > 0 and not parses(argv):
                    continue  # argparse refuses it whatever the base: seen under the first base
                o = ledger.record(run(argv), command, case.option, case.label + (f" (base {i})" if i else ""),
                                  fuzzed=(opt.flag,))
                if o.code == 2 and command in HAS_NO_PROGRESS:  # the same run with the bar on: none before the error
                    argv_bar = base_argv(command, i, tmp_path, progress=True) + list(case.tokens)
                    ob = run(argv_bar)
                    if ob.code == 2 and strip_bar(ob.err)[1]:
                        ledger.findings.append(Finding("progress bar before an error", command, case.option,
                                                       case.label, argv_bar, repr(ob.err[-200:]), round(ob.seconds, 2)))
    ledger.dump(f"numeric:{command}")
    if ledger.findings:
        pytest.fail(ledger.report(f"herdkit {command}, numeric options"), pytrace=False)


@pytest.mark.parametrize("command", WITH_PATH_OR_TEXT)
def test_other_options_with_odd_values(command, warm, tmp_path, monkeypatch):
    """Path options (missing parent, a folder, garbage files, ...) and free-text options, under the first base."""
    monkeypatch.chdir(tmp_path)
    opts = [o for o in OPTIONS.get(command, []) if o.kind in ("path", "text")]
    bases = _working_bases(warm, command)
    if not bases:
        pytest.fail(f"no working base invocation for {command}; see test_every_command_has_a_working_base")
    ledger = Ledger()
    for opt in opts:
        cases = path_cases(opt, tmp_path) if opt.kind == "path" else text_cases(opt)
        for case in cases:
            argv = base_argv(command, bases[0], tmp_path) + list(case.tokens)
            ledger.record(run(argv), command, case.option, case.label, fuzzed=(opt.flag,))
    ledger.dump(f"other:{command}")
    if ledger.findings:
        pytest.fail(ledger.report(f"herdkit {command}, path and text options"), pytrace=False)


def _store_options() -> list[Option]:
    """Folder options of commands that can --resume: a chunk store."""
    return [o for c in OPTIONS for o in OPTIONS[c]
            if o.kind == "path" and not _suffix(o) and "--resume" in OPTION_STRINGS[c]
            and (o.dest == "store" or "STORE" in o.metavar)]


@pytest.mark.parametrize("opt", _store_options(), ids=lambda o: f"{o.command}{o.flag}")
def test_damaged_store_is_refused_or_recomputed(opt, warm, tmp_path, monkeypatch):
    """A finished store, damaged, then run again (with and without --resume): never an internal message."""
    monkeypatch.chdir(tmp_path)
    command = opt.command
    bases = _working_bases(warm, command)
    if not bases:
        pytest.skip("no working base")
    base = [t for t in base_argv(command, bases[-1], tmp_path)]
    if opt.flag in base:  # the base has its own store: use ours instead
        j = base.index(opt.flag)
        del base[j:j + 2]

    def damage_all(store: Path, how: str) -> None:
        files = [p for p in store.rglob("*") if p.is_file()]
        for p in files:
            if how == "garbage chunks" and p.suffix == ".npz":
                p.write_bytes(b"PK\x03\x04 garbage")
            elif how == "empty chunks" and p.suffix == ".npz":
                p.write_bytes(b"")
            elif how == "garbage checksums" and p.suffix not in (".npz", ".json"):
                p.write_text("zz\n")
            elif how == "truncated manifest" and p.name == "manifest.json":
                p.write_text(p.read_text()[: len(p.read_text()) // 2])
            elif how == "manifest with odd numbers" and p.name == "manifest.json":
                meta = json.loads(p.read_text())
                meta["n_chunks"] = -1
                p.write_text(json.dumps(meta))
            elif how == "chunk folder replaced by a file" and p.parent != store:
                sub = p.parent
                shutil.rmtree(sub)
                sub.write_text("x")
                return

    ledger = Ledger()
    for how in ("garbage chunks", "empty chunks", "garbage checksums", "truncated manifest",
                "manifest with odd numbers", "chunk folder replaced by a file"):
        store = tmp_path / f"store-{how.replace(' ', '-')}"
        first = run(base + [f"{opt.flag}={store}"])
        if first.code != 0:
            ledger.record(first, command, opt.flag, f"fresh store ({how})")
            continue
        damage_all(store, how)
        for extra in (["--resume"], []):
            ledger.record(run(base + [f"{opt.flag}={store}", *extra]), command, opt.flag, f"{how} {' '.join(extra)}".strip())
    ledger.dump(f"store:{command}{opt.flag}")
    if ledger.findings:
        pytest.fail(ledger.report(f"herdkit {command} {opt.flag}, damaged stores"), pytrace=False)


# ----------------------------------------------------------------------------- property test


def _text_number():
    return st.one_of(
        st.sampled_from(ODD),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers().map(str),
    )


def _value_tokens(opt: Option):
    f = opt.flag
    if opt.shape == "list":
        return st.lists(_text_number(), min_size=max(1, opt.nargs - 1), max_size=opt.nargs + 1).map(lambda v: [f, *v])
    if opt.shape == "pair":
        pair = st.tuples(_text_number(), _text_number()).map(",".join)
        return st.one_of(pair, _text_number()).map(lambda v: [f"{f}={v}"])
    if opt.shape == "grid":
        grid = st.one_of(
            _text_number(),
            st.lists(_text_number(), min_size=1, max_size=3).map(",".join),
            st.tuples(_text_number(), _text_number(), st.integers(-2, 4)).map(lambda t: f"{t[0]}:{t[1]}:{t[2]}"),
            st.sampled_from(GRID_ODD),
        )
        return grid.map(lambda v: [f"{f}={v}"])
    return _text_number().map(lambda v: [f"{f}={v}"])


FUZZABLE = [c for c in COMMANDS if numeric_options(c) and BASES.get(c)]


def test_property_random_numeric_options(warm, tmp_path, monkeypatch):
    """1-3 numeric options of a random command with random odd values (Hypothesis, derandomized)."""
    monkeypatch.chdir(tmp_path)
    ledger = Ledger()

    @settings(max_examples=MAX_EXAMPLES, deadline=None, derandomize=True, database=None,
              phases=(Phase.explicit, Phase.generate), suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large])
    @given(data=st.data())
    def prop(data):
        command = data.draw(st.sampled_from(FUZZABLE), label="command")
        bases = _working_bases(warm, command)
        if not bases:
            return
        i = data.draw(st.sampled_from(bases), label="base")
        opts = data.draw(st.lists(st.sampled_from(numeric_options(command)), min_size=1, max_size=3,
                                  unique_by=lambda o: o.flag), label="options")
        tokens: list[str] = []
        for opt in opts:
            tokens += data.draw(_value_tokens(opt), label=opt.flag)
        argv = base_argv(command, i, tmp_path) + tokens
        ledger.record(run(argv), command, " ".join(o.flag for o in opts), shlex.join(tokens),
                      fuzzed=tuple(o.flag for o in opts))

    prop()
    ledger.dump("property")
    if ledger.findings:
        pytest.fail(ledger.report(f"property test ({MAX_EXAMPLES} examples)"), pytrace=False)
