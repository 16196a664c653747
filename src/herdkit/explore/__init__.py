"""``herdkit explore``: a local web app to move the model's parameters and watch the herd and its basin change.

Built on Panel and Bokeh (``pip install "herdkit[explore]"``) and served on 127.0.0.1 only.
The app is thin: the equilibria and their stability are
:func:`herdkit.stability.theory_report`'s, the herd is
:func:`herdkit.stochastic.simulate_sde`'s (:func:`herdkit.simulate` without noise), the
basin map is :func:`herdkit.roa.basin.basin`'s; the app draws them.

Use from Python (e.g. in a notebook, or to build the page without serving it)::

    from herdkit.explore import Explorer, Settings
    app = Explorer(Settings(omega=3.0))
    app.equilibrium_rows        # what the table shows
    app.set(kappa=0.8)          # move a control; the views recompute
    app.layout                  # the Panel page

or serve it: :func:`serve` (the command line's ``herdkit explore``).
"""

from ._app import CONTROL_LABELS, TITLE, Explorer, page_message
from ._compute import DT, LAW_NAMES, LIMITS, MAX_FRAMES, Settings, basin_case, initial_flock
from ._serve import ADDRESS, DEFAULT_PORT, PortInUse, check_port, serve

__all__ = ["Explorer", "Settings", "serve", "check_port", "PortInUse", "DEFAULT_PORT", "ADDRESS", "TITLE", "LIMITS",
           "LAW_NAMES", "DT", "MAX_FRAMES", "CONTROL_LABELS", "basin_case", "initial_flock", "page_message"]
