"""The Panel app of ``herdkit explore``: controls, and views of what :mod:`herdkit.explore._compute` returns.

Nothing of the science is computed here: the equilibria and their stability come from
:func:`herdkit.stability.theory_report`, the herd from :func:`herdkit.stochastic.simulate_sde`,
the basin map from :func:`herdkit.roa.basin.basin`; this module turns them into Bokeh
plots and HTML.
"""

from __future__ import annotations

import html
import math
import re
import time
from typing import Any

import numpy as np

from ._compute import (
    LAW_NAMES,
    LIMITS,
    Settings,
    compute_basin,
    compute_herd,
    compute_theory,
    initial_flock,
)

__all__ = ["Explorer", "TITLE", "CONTROL_LABELS", "page_message"]

TITLE = "herdkit explore"

CONTROL_LABELS = {
    "k": "k", "omega": "ω", "R": "R", "k1": "k1", "kappa": "κ", "law": "evader law", "p": "p", "length": "length",
    "v_max": "v_max", "noise": "σ_e", "evaders": "evaders", "seed": "seed", "t_final": "t_final",
    "grid": "basin grid",
}
"""Setting → the label of its control, for messages shown in the page."""

_VIEWS = ("controls", "equilibria", "herd", "basin")
_BACKTICKED = re.compile(r"`([^`]+)`")
GRIDS = (16, 32, 48, 64, 96, 128)
FRAMES = {"turning frame (u, v)": "uv", "fixed frame (x, y)": "xy"}


def page_message(exc: BaseException) -> str:
    """One sentence for the page: the library's backticked argument names as the app's control labels."""
    from ..cli import as_option_message

    text = as_option_message(str(exc), {name: label for name, label in CONTROL_LABELS.items()})
    return " ".join(text.split())


def _html_message(text: str) -> str:
    out = html.escape(text)
    return _BACKTICKED.sub(lambda m: f"<code>{m.group(1)}</code>", out)


def _fmt(x: Any, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, complex):
        if not (math.isfinite(x.real) and math.isfinite(x.imag)):
            return "—"
        if x.imag == 0.0:
            return f"{x.real:.4g}"
        return f"{x.real:.4g} {'+' if x.imag >= 0 else '−'} {abs(x.imag):.4g}i"
    x = float(x)
    return f"{x:.{digits}g}" if math.isfinite(x) else "—"


class Explorer:
    """The app for one browser session: its controls, its views and what they show now.

    Parameters
    ----------
    settings : Settings, optional
        The controls' initial values (default: the paper's worked example, κ = 1, five evaders, no noise).
    debounce_ms : int
        When served, a change recomputes this long after the last change (changes in between are merged);
        0 (or no Bokeh document, as in a script) recomputes at once.
    basin : bool
        Whether the basin map is on at the start (its checkbox turns it on and off).

    Attributes
    ----------
    settings : Settings
        The settings of the views shown now (the last valid state of the controls).
    errors : dict
        View name (``controls``, ``equilibria``, ``herd``, ``basin``) → the one-sentence message shown in its
        place, for the views whose last recomputation was refused.
    refusals : dict
        The same views → the exception behind the message (its text names the library's arguments).
    theory, trajectory, basin_result
        The last results of :func:`~herdkit.explore._compute.compute_theory`, ``compute_herd`` and
        ``compute_basin`` (None where refused or off).
    equilibrium_rows : list of dict
        The rows of the equilibria table (r, psi, u, v, pursuer_radius, kind, detail, rate, follower_kind,
        flock_kind, label).
    layout : panel.viewable.Viewable
        The page.
    """

    def __init__(self, settings: Settings | None = None, *, debounce_ms: int = 300, basin: bool = True) -> None:
        import panel as pn

        self.settings = Settings() if settings is None else settings
        self.errors: dict[str, str] = {}
        self.refusals: dict[str, BaseException] = {}
        self.theory = self.trajectory = self.basin_result = None
        self.equilibrium_rows: list[dict] = []
        self.seconds: dict[str, float] = {}
        self._keys: dict[str, Any] = {}
        self._debounce = int(debounce_ms)
        self._doc = pn.state.curdoc
        self._pending = None
        self._holding = False
        self._frames: dict[str, np.ndarray] = {}
        self._build_controls(basin)
        self._build_views()
        self.recompute()

    # ------------------------------------------------------------------ controls

    def _build_controls(self, basin_on: bool) -> None:
        import panel as pn

        s = self.settings

        def slider(name, label, start, end, step, cls=pn.widgets.FloatSlider):
            value = getattr(s, name)
            # a start value outside the usual range widens it (never clamped)
            return cls(label=label, start=min(start, value), end=max(end, value), step=step, value=value,
                       sizing_mode="stretch_width")

        c: dict[str, Any] = {
            "k": slider("k", "k: repulsion strength", 0.1, 5.0, 0.05),
            "omega": slider("omega", "ω: pursuer angular velocity", 0.1, 10.0, 0.1),
            "R": slider("R", "R: initial pursuer radius", 0.2, 5.0, 0.05),
            "k1": slider("k1", "k1: spiral gain (0 = circle law)", 0.0, 3.0, 0.05),
            "kappa": slider("kappa", "κ: leader's initial radius", 0.05, 4.0, 0.05),
            "law": pn.widgets.Select(label="evader law s(d)", options=list(LAW_NAMES), value=s.law,
                                     sizing_mode="stretch_width"),
            "p": slider("p", "p: exponent (inverse-power, saturated)", 0.5, 4.0, 0.1),
            "length": slider("length", "length: decay length (exponential)", 0.1, 5.0, 0.05),
            "v_max": slider("v_max", "v_max: top speed (saturated)", 0.1, 5.0, 0.05),
            "noise": slider("noise", "σ_e: evader noise", 0.0, 0.5, 0.005),
            "evaders": slider("evaders", "evaders", 1, LIMITS["evaders"], 1, pn.widgets.IntSlider),
            "seed": pn.widgets.IntInput(label="seed (followers' starts and noise)", value=s.seed, start=0,
                                        sizing_mode="stretch_width"),
            "t_final": slider("t_final", "t_final: length of the run and of the basin's integrations",
                              5.0, LIMITS["t_final"], 5.0),
            "grid": pn.widgets.Select(label="basin grid N (N × N cells)",
                                      options=sorted({*GRIDS, s.grid}), value=s.grid, sizing_mode="stretch_width"),
        }
        self.controls = c
        self.basin_toggle = pn.widgets.Checkbox(label="compute the basin map", value=basin_on)
        self.frame = pn.widgets.RadioButtonGroup(options=list(FRAMES), value=next(iter(FRAMES)))
        self.player = pn.widgets.Player(label="time", start=0, end=1, value=0, interval=80, loop_policy="loop",
                                        show_loop_controls=False, sizing_mode="stretch_width")
        for w in c.values():
            w.param.watch(self._changed, "value")
        self.basin_toggle.param.watch(self._changed, "value")
        self.frame.param.watch(lambda *_: self._draw_herd(), "value")
        self.player.param.watch(lambda ev: self._draw_frame(ev.new), "value")
        self._enable_law_parameters()

    def _enable_law_parameters(self) -> None:
        from ._compute import _LAW_TAKES

        takes = _LAW_TAKES[self.controls["law"].value]
        for name in ("p", "length", "v_max"):
            self.controls[name].disabled = name not in takes
        self.controls["kappa"].label = ("κ: leader's initial radius" if self.controls["k1"].value > 0
                                       else "κ: leader's initial radius (no role in the circle law's equilibria)")

    def set(self, **values: Any) -> None:
        """Move controls as a user would (``explorer.set(omega=3.0)``); the views recompute (at once when not
        served)."""
        unknown = set(values) - set(self.controls)
        if unknown:
            raise ValueError(f"unknown control {sorted(unknown)[0]!r}; the controls are {', '.join(self.controls)}.")
        self._holding = True  # one recomputation for all the values
        try:
            for name, value in values.items():
                w = self.controls[name]
                if hasattr(w, "end") and w.end is not None and isinstance(value, (int, float)):
                    w.param.update(start=min(w.start, value), end=max(w.end, value))
                w.value = value
        finally:
            self._holding = False
        self._changed()

    def _changed(self, *events) -> None:
        self._enable_law_parameters()
        if self._holding:
            return
        if self._doc is None or self._debounce <= 0:
            self.recompute()
            return
        if self._pending is not None:
            try:
                self._doc.remove_timeout_callback(self._pending)
            except ValueError:  # already fired
                pass
        self._pending = self._doc.add_timeout_callback(self._fire, self._debounce)

    def _fire(self) -> None:
        self._pending = None
        self.recompute()

    def _settings_from_controls(self) -> Settings:
        values = {name: w.value for name, w in self.controls.items()}
        values["t_final"] = float(values["t_final"])
        return self.settings.replace(**values)

    # ------------------------------------------------------------------ views

    def _build_views(self) -> None:
        import panel as pn
        from bokeh.models import ColumnDataSource, LinearColorMapper
        from bokeh.plotting import figure

        from ..roa.basin import CLASS_COLORS

        self.src_trails = ColumnDataSource(dict(xs=[], ys=[], color=[]))
        self.src_now = ColumnDataSource(dict(x=[], y=[], color=[]))
        self.src_pursuer = ColumnDataSource(dict(x=[], y=[]))
        self.src_pursuer_trail = ColumnDataSource(dict(x=[], y=[]))
        self.src_eq = ColumnDataSource(dict(x=[], y=[], color=[]))
        herd = figure(title="the herd", width=480, height=460, match_aspect=True, tools="pan,wheel_zoom,reset,save",
                      x_axis_label="u", y_axis_label="v")
        herd.multi_line("xs", "ys", source=self.src_trails, line_color="color", line_alpha=0.35, line_width=1)
        herd.line("x", "y", source=self.src_pursuer_trail, line_color="#555555", line_alpha=0.5)
        herd.scatter("x", "y", source=self.src_eq, marker="x", size=14, line_width=3, color="color",
                     legend_label="equilibria (turning frame)")
        herd.scatter("x", "y", source=self.src_now, size=8, color="color", legend_label="evaders (leader red)")
        herd.scatter("x", "y", source=self.src_pursuer, marker="triangle", size=12, color="black",
                     legend_label="pursuer")
        herd.scatter([0.0], [0.0], marker="cross", size=12, color="green", legend_label="target")
        herd.legend.location = "top_left"
        herd.legend.label_text_font_size = "8pt"
        self.herd_figure = herd

        self.src_basin = ColumnDataSource(dict(image=[], x=[], y=[], dw=[], dh=[]))
        self.src_basin_eq = ColumnDataSource(dict(x=[], y=[], color=[]))
        self.src_basin_marks = ColumnDataSource(dict(x=[], y=[], marker=[], color=[]))
        bas = figure(title="basin map", width=480, height=460, match_aspect=True, tools="pan,wheel_zoom,reset,save",
                     x_axis_label="u = x at t = 0", y_axis_label="v = y at t = 0")
        bas.image("image", x="x", y="y", dw="dw", dh="dh", source=self.src_basin,
                  color_mapper=LinearColorMapper(palette=list(CLASS_COLORS), low=-0.5, high=4.5))
        bas.scatter("x", "y", source=self.src_basin_eq, marker="x", size=14, line_width=3, color="color")
        bas.scatter("x", "y", source=self.src_basin_marks, marker="marker", size=11, color="color")
        self.basin_figure = bas

        self.message = {v: pn.pane.HTML("", sizing_mode="stretch_width") for v in _VIEWS}
        self.status = pn.pane.HTML("", sizing_mode="stretch_width")
        self.table = pn.pane.HTML("", sizing_mode="stretch_width")
        self.basin_legend = pn.pane.HTML("", sizing_mode="stretch_width")
        self.herd_caption = pn.pane.HTML("", sizing_mode="stretch_width")
        controls = pn.Column(
            pn.pane.Markdown("### model"), *[self.controls[n] for n in ("k", "omega", "R", "k1", "kappa", "law", "p",
                                                                        "length", "v_max")],
            pn.pane.Markdown("### flock and run"), *[self.controls[n] for n in ("evaders", "seed", "noise", "t_final")],
            pn.pane.Markdown("### basin map"), self.controls["grid"], self.basin_toggle,
            self.message["controls"], width=330)
        views = pn.Column(
            self.status,
            pn.Row(pn.Column(self.herd_figure, self.frame, self.player, self.herd_caption, self.message["herd"],
                             width=490),
                   pn.Column(self.basin_figure, self.basin_legend, self.message["basin"], width=490)),
            pn.pane.Markdown("### equilibria of the farthest evader (turning frame) and their stability"),
            self.table, self.message["equilibria"])
        self.layout = pn.Column(
            pn.pane.Markdown(f"# {TITLE}\nPlanar herding of many evaders by one pursuer (Singh & Chakraborty, "
                             "arXiv 2505.10048): move the controls, and the equilibria, the herd and its basin "
                             "follow."),
            pn.Row(controls, views))

    # ------------------------------------------------------------------ recomputation

    def _set_error(self, view: str, text: str | None) -> None:
        if text:
            self.errors[view] = text
            self.message[view].object = (f'<div class="herdkit-error" style="color:#a00;font-weight:bold">'
                                         f"{_html_message(text)}</div>")
        else:
            self.errors.pop(view, None)
            self.message[view].object = ""

    def recompute(self) -> None:
        """Read the controls and bring every view up to date (each view only when its inputs changed).

        A refused setting leaves the views at the last valid one and shows the sentence under the controls;
        a view whose computation is refused shows its sentence in its place. Nothing raises.
        """
        try:
            s = self._settings_from_controls()
        except (ValueError, TypeError) as exc:
            self.refusals["controls"] = exc
            self._set_error("controls", page_message(exc))
            return
        self.refusals.pop("controls", None)
        self._set_error("controls", None)
        self.settings = s
        for view in ("equilibria", "herd"):
            self._run_view(view, s)
        if self._doc is not None and self._debounce > 0 and self._keys.get("basin") != self._key("basin", s):
            # served: send the equilibria and the herd first, and compute the (slower) basin map right after
            self.basin_legend.object = "<small><b>computing the basin map …</b></small>"
            self._doc.add_timeout_callback(self._basin_later, 50)
        else:
            self._run_view("basin", s)
        self._show_status()

    def _basin_later(self) -> None:
        self._run_view("basin", self.settings)
        self._show_status()

    def _key(self, view: str, s: Settings) -> tuple:
        """What ``view`` depends on: it is recomputed only when this changes."""
        model_key = (s.k, s.omega, s.R, s.k1, s.law, s.p, s.length, s.v_max)
        if view == "equilibria":
            return (model_key, s.kappa)
        if view == "herd":
            return (model_key, s.kappa, s.evaders, s.seed, s.noise, s.t_final)
        return (model_key, s.kappa, s.grid, s.t_final, self.basin_toggle.value)

    def _run_view(self, view: str, s: Settings) -> None:
        key = self._key(view, s)
        if self._keys.get(view) == key:
            return
        update = {"equilibria": self._update_theory, "herd": self._update_herd, "basin": self._update_basin}[view]
        t0 = time.perf_counter()
        try:
            update(s)
            self.refusals.pop(view, None)
            self._set_error(view, None)
        except (ValueError, TypeError, OverflowError) as exc:
            self.refusals[view] = exc
            self._clear(view)
            self._set_error(view, page_message(exc))
        except Exception as exc:  # a bug: said in the page, the server goes on
            self.refusals[view] = exc
            self._clear(view)
            self._set_error(view, f"internal error ({type(exc).__name__}: {exc}); this is a bug in herdkit, "
                                  f"please report it with the settings.")
        self._keys[view] = key
        self.seconds[view] = time.perf_counter() - t0

    def _show_status(self) -> None:
        s = self.settings
        try:
            described = s.model().describe()
        except (ValueError, TypeError):  # pragma: no cover - the settings were validated
            described = ""
        took = ", ".join(f"{v} {t:.2f} s" for v, t in self.seconds.items())
        self.status.object = (f"<div><b>model</b>: {html.escape(described)}; κ = {s.kappa:g}. "
                              f"<small>(last computations: {html.escape(took)})</small></div>")

    def _clear(self, view: str) -> None:
        if view == "equilibria":
            self.theory, self.equilibrium_rows = None, []
            self.table.object = ""
            self._draw_equilibria()
        elif view == "herd":
            self.trajectory = None
            self._frames = {}
            self._draw_herd()
        else:
            self.basin_result = None
            self.src_basin.data = dict(image=[], x=[], y=[], dw=[], dh=[])
            self.src_basin_eq.data = dict(x=[], y=[], color=[])
            self.src_basin_marks.data = dict(x=[], y=[], marker=[], color=[])
            self.basin_legend.object = ""

    def _update_theory(self, s: Settings) -> None:
        rep = compute_theory(s)
        self.theory = rep
        rows = []
        for eq, st in zip(rep.equilibria, rep.stabilities):
            rows.append(dict(r=eq.r, psi=eq.psi, u=eq.u, v=eq.v, pursuer_radius=eq.pursuer_radius, kind=st.kind,
                             detail=st.detail, rate=st.rate, eigenvalues=[complex(z) for z in st.eigenvalues],
                             follower_kind=st.follower_kind, flock_kind=st.flock_kind, label=eq.label,
                             multiplicity=eq.multiplicity, note=st.note))
        self.equilibrium_rows = rows
        self.table.object = self._table_html(rep, rows)
        self._draw_equilibria()

    def _draw_equilibria(self) -> None:
        # the equilibria are fixed points of the turning frame only
        rows = self.equilibrium_rows if FRAMES[self.frame.value] == "uv" else []
        self.src_eq.data = dict(x=[r["u"] for r in rows], y=[r["v"] for r in rows],
                                color=["#2ca02c" if r["kind"] == "stable" else "#d62728" for r in rows])

    def _table_html(self, rep, rows: list[dict]) -> str:
        head = ("<tr><th>r*</th><th>ψ*</th><th>u*</th><th>v*</th><th>R* (pursuer)</th><th>farthest evader</th>"
                "<th>eigenvalues</th><th>rate</th><th>followers</th><th>flock</th></tr>")
        body = []
        for r in rows:
            kind = r["kind"] if r["detail"] in ("", r["kind"]) else f"{r['kind']} ({r['detail']})"
            if r["multiplicity"] > 1:
                kind += ", double root"
            body.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in (
                _fmt(r["r"]), _fmt(r["psi"]), _fmt(r["u"]), _fmt(r["v"]), _fmt(r["pursuer_radius"]), kind,
                ", ".join(_fmt(z) for z in r["eigenvalues"]), _fmt(r["rate"], 4), r["follower_kind"] or "—",
                r["flock_kind"] or "—")) + "</tr>")
        out = [f'<table class="herdkit-equilibria" border="1" style="border-collapse:collapse">{head}'
               f'{"".join(body)}</table>']
        if not rows:
            out = [f"<p>no equilibrium: {html.escape(rep.reason or 'none found')}</p>"]
        conds = [c for c in rep.conditions.values() if c.applies]
        if conds:
            out.append("<p><b>the paper's conditions</b> (reported, not enforced): " + "; ".join(
                f"{html.escape(c.statement)}: {'holds' if c.holds else 'fails'}" for c in conds) + "</p>")
        notes = [*rep.notes, *{r["note"] for r in rows if r["note"]}]
        if rep.undecided:
            notes.append("undecided intervals: " + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in rep.undecided))
        out += [f"<p><small>note: {html.escape(n)}</small></p>" for n in notes]
        return "".join(out)

    def _update_herd(self, s: Settings) -> None:
        self.trajectory = compute_herd(s)
        self._frames = {}
        self._draw_herd()

    def _draw_herd(self) -> None:
        traj = self.trajectory
        frame = FRAMES[self.frame.value]
        self.herd_figure.xaxis.axis_label = "u" if frame == "uv" else "x"
        self.herd_figure.yaxis.axis_label = "v" if frame == "uv" else "y"
        self._draw_equilibria()
        if traj is None:
            for src in (self.src_trails, self.src_now):
                src.data = {k: [] for k in src.data}
            self.src_pursuer.data = self.src_pursuer_trail.data = dict(x=[], y=[])
            self.herd_caption.object = ""
            return
        ev, pu = traj.positions(frame), traj.pursuer_positions(frame)
        self._frames = {"evaders": ev, "pursuer": pu}
        colors = ["#d62728" if i == traj.leader else "#1f77b4" for i in range(traj.n_evaders)]
        self.src_trails.data = dict(xs=[ev[:, i, 0] for i in range(ev.shape[1])],
                                    ys=[ev[:, i, 1] for i in range(ev.shape[1])], color=colors)
        self.src_pursuer_trail.data = dict(x=pu[:, 0], y=pu[:, 1])
        last = len(traj.t) - 1
        self.player.param.update(end=max(last, 1), value=min(self.player.value, last))
        self._draw_frame(self.player.value)
        noise = f", σ_e = {self.settings.noise:g} (seed {self.settings.seed})" if self.settings.noise else ""
        self.herd_caption.object = (f"<small>{traj.n_evaders} evader(s){html.escape(noise)}; status "
                                    f"<b>{html.escape(traj.status.value)}</b>: {html.escape(traj.message)}; "
                                    f"final leader radius {traj.final_radii[traj.leader]:.6g}, pursuer radius "
                                    f"{traj.final_pursuer_radius:.6g}.</small>")

    def _draw_frame(self, i: int) -> None:
        if not self._frames or self.trajectory is None:
            return
        ev, pu = self._frames["evaders"], self._frames["pursuer"]
        i = int(min(max(i, 0), len(ev) - 1))
        colors = ["#d62728" if j == self.trajectory.leader else "#1f77b4" for j in range(ev.shape[1])]
        self.src_now.data = dict(x=ev[i, :, 0], y=ev[i, :, 1], color=colors)
        self.src_pursuer.data = dict(x=[pu[i, 0]], y=[pu[i, 1]])
        self.herd_figure.title.text = f"the herd at t = {self.trajectory.t[i]:.2f}"

    def _update_basin(self, s: Settings) -> None:
        if not self.basin_toggle.value:
            self._clear("basin")
            self.basin_legend.object = "<small>the basin map is off.</small>"
            return
        from ..roa.basin import CLASS_COLORS, CLASS_NAMES, basin_classes

        res = compute_basin(s)
        self.basin_result = res
        cls = basin_classes(res)
        xmin, xmax, ymin, ymax = res.extent
        self.src_basin.data = dict(image=[cls.astype(float)], x=[xmin], y=[ymin], dw=[xmax - xmin],
                                   dh=[ymax - ymin])
        eqs = [e for e in res.equilibria if "u" in e]
        self.src_basin_eq.data = dict(x=[e["u"] for e in eqs], y=[e["v"] for e in eqs],
                                      color=["#006400" if e.get("stable") else "#8b0000" for e in eqs])
        flock = initial_flock(s)
        marks = [(s.R, 0.0, "triangle", "black")]
        if res.case == "follower":
            marks.append((flock[0, 0], flock[0, 1], "circle", "#d62728"))
        self.src_basin_marks.data = dict(x=[m[0] for m in marks], y=[m[1] for m in marks],
                                         marker=[m[2] for m in marks], color=[m[3] for m in marks])
        what = {"follower": f"S^i: where a follower ends when the leader starts at (κ, 0) = ({s.kappa:g}, 0)",
                "farthest": "S: where the farthest evader ends (κ = each start's own radius)",
                "circle": "the circle law's basin of (r_s2, ψ_s2)"}[res.case]
        counts = [int(np.sum(cls == j)) for j in range(len(CLASS_NAMES))]
        swatches = " ".join(
            f'<span style="display:inline-block;width:0.9em;height:0.9em;background:{c};border:1px solid #888">'
            f"</span> {html.escape(n)} {k}" for n, c, k in zip(CLASS_NAMES, CLASS_COLORS, counts))
        note = f"; {html.escape(res.basin_note)}" if res.basin_note else ""
        self.basin_figure.title.text = f"basin map ({res.case} case, {res.grid} × {res.grid})"
        self.basin_legend.object = (f"<small>{html.escape(what)}; in the basin: {res.fraction:.1%} of the cells, "
                                    f"area {res.area:.4g}{note}.<br>{swatches}<br>× equilibria (dark green stable), "
                                    f"▲ the pursuer's start (R, 0).</small>")

    # ------------------------------------------------------------------ summary

    def summary(self) -> str:
        """One line on what the views show now (``herdkit explore --check`` prints it)."""
        parts = [f"{len(self.equilibrium_rows)} equilibri{'um' if len(self.equilibrium_rows) == 1 else 'a'} ("
                 + ", ".join(r["kind"] for r in self.equilibrium_rows) + ")" if self.theory is not None else
                 "no equilibria"]
        if self.trajectory is not None:
            parts.append(f"a {self.trajectory.n_evaders}-evader run to t = {self.trajectory.t[-1]:g} "
                         f"({self.trajectory.status.value})")
        if self.basin_result is not None:
            r = self.basin_result
            parts.append(f"a {r.grid} x {r.grid} {r.case} basin map ({r.fraction:.1%} in the basin)")
        return ", ".join(parts)

