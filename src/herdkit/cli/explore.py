"""``herdkit explore``: the interactive web app (herdkit.explore), served on 127.0.0.1."""

from __future__ import annotations

import argparse
import sys

from ..params import DEFAULT_KAPPA
from ._common import add_kappa_argument, add_law_arguments, integer, model_from_args, nonnegative_real, positive_real

def _defaults() -> dict:
    """The app's start values of the flock, the run and the basin map: :class:`herdkit.explore.Settings`'s defaults
    (the model's are the shared model options')."""
    import dataclasses

    from ..explore import Settings

    return {f.name: f.default for f in dataclasses.fields(Settings)}


def register(sub) -> None:
    from ..explore._compute import LIMITS, MIN_GRID
    from ..explore._serve import DEFAULT_PORT

    DEFAULTS = _defaults()

    p = sub.add_parser(
        "explore",
        help="a local web app: move omega, R, ... and watch the equilibria, the herd and its basin change",
        description=(
            "Serve an interactive page on http://127.0.0.1:PORT/ (this machine only) with controls for the model "
            "(k, omega, R, k1, kappa, the evader law and its parameter), the flock (number of evaders, seed, evader "
            "noise sigma_e) and the run's length, and live views of the equilibria with their stability, an "
            "animation of the herd and the basin map. The options give the controls' start values. Ctrl-C stops "
            "the server. --check builds the page once without serving it."
        ),
    )
    add_law_arguments(p)
    add_kappa_argument(p, "the leader's initial radius kappa = r0(0): evader 0 starts at (kappa, 0)")
    g = p.add_argument_group("flock, run and basin map (start values of the controls)")
    g.add_argument("--evaders", type=integer, default=DEFAULTS["evaders"], metavar="N",
                   help=f"evaders: the leader and N - 1 followers uniform in the disc of radius kappa (1 to "
                        f"{LIMITS['evaders']}, default {DEFAULTS['evaders']})")
    g.add_argument("--seed", type=integer, default=DEFAULTS["seed"],
                   help=f"seed of the followers' starts and of the noise (default {DEFAULTS['seed']})")
    g.add_argument("--noise", type=nonnegative_real, default=DEFAULTS["noise"], metavar="SIGMA",
                   help=f"evader noise sigma_e: dx = f dt + sigma_e dW (at most {LIMITS['noise']:g}, default 0)")
    g.add_argument("--t-final", type=positive_real, default=DEFAULTS["t_final"],
                   help=f"length of the run and longest integration of the basin map (at most "
                        f"{LIMITS['t_final']:g}, and omega * t_final at most {LIMITS['phase']:g} rad; default "
                        f"{DEFAULTS['t_final']:g})")
    g.add_argument("--grid", type=integer, default=DEFAULTS["grid"], metavar="N",
                   help=f"basin map of N x N cells ({MIN_GRID} to {LIMITS['grid']}, default {DEFAULTS['grid']})")
    g.add_argument("--no-basin", action="store_true", help="start with the basin map off (its checkbox turns it on)")
    s = p.add_argument_group("server")
    s.add_argument("--port", type=integer, default=DEFAULT_PORT,
                   help=f"TCP port on 127.0.0.1 (default {DEFAULT_PORT})")
    s.add_argument("--no-browser", action="store_true", help="do not open the page in the default browser")
    s.add_argument("--check", action="store_true",
                   help="build the page once at the start values (every view computed, as the first visitor would "
                        "see it), print a one-line summary and exit without serving; exit 2 if a view refuses them")
    p.set_defaults(run=run, option_aliases={"law": "--evader-law"})


def settings_from_args(args: argparse.Namespace):
    """The app's start :class:`herdkit.explore.Settings` from the options."""
    from ..explore import Settings

    model = model_from_args(args)
    kappa = DEFAULT_KAPPA if args.kappa is None else args.kappa
    return Settings.from_model(model, kappa=kappa, noise=args.noise, evaders=args.evaders, seed=args.seed,
                               t_final=args.t_final, grid=args.grid)


def run(args: argparse.Namespace) -> int:
    from ..explore import Explorer, check_port, serve

    check_port(args.port)
    try:
        import bokeh  # noqa: F401
        import panel  # noqa: F401
    except ImportError:
        print('herdkit explore: error: the app needs Panel and Bokeh; install them with pip install "herdkit[explore]".',
              file=sys.stderr)
        return 1
    settings = settings_from_args(args)
    # the page at the start values, built once: a view that refuses them is bad input (and Numba is warm after)
    app = Explorer(settings, basin=not args.no_basin, debounce_ms=0)
    for view in ("controls", "equilibria", "herd", "basin"):
        exc = app.refusals.get(view)
        if isinstance(exc, (ValueError, TypeError)):
            raise type(exc)(str(exc)) from None
        if exc is not None:
            raise exc
    if args.check:
        print(f"herdkit explore: the page builds: {app.summary()}; nothing served (--check).")
        return 0

    def ready(url: str) -> None:
        print(f"herdkit explore: serving {url} (Ctrl-C stops)", flush=True)

    serve(settings, port=args.port, show=not args.no_browser, basin=not args.no_basin, on_ready=ready)
    print("herdkit explore: stopped.", flush=True)
    sys.stdout.flush()
    return 0
