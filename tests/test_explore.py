"""herdkit explore: the app object (built without serving), its command line and its server."""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.explore import Explorer, Settings, initial_flock
from herdkit.roa.basin import basin, basin_classes
from herdkit.stability import theory_report


def rounds_to(value, printed: str) -> bool:
    decimals = len(printed.split(".")[1])
    return f"{value:.{decimals}f}" == printed


@pytest.fixture(scope="module")
def paper_app():
    # the paper's worked example: spiral law k = 1, omega = 2, R = 2, k1 = 1, the leader at kappa = 1
    return Explorer(Settings(grid=32))


# ----------------------------------------------------------------------------- the views show herdkit's science


def test_paper_example_equilibrium_in_the_table(paper_app):
    app = paper_app
    assert app.errors == {}
    rows = app.equilibrium_rows
    assert len(rows) == 1  # one equilibrium for the worked example (tests/test_equilibria.py)
    eq = rows[0]
    # the paper's Figs 5-6 print r* = 0.4458 and R* = 1.149 for omega = 2 (tests/test_equilibria.py), and psi* is
    # 1.1724 for kappa = 1 (tests/test_equilibria.py: the paper's Fig 10 prints 1.1728, which is not kappa = 1's)
    assert rounds_to(eq["r"], "0.4458") and rounds_to(eq["pursuer_radius"], "1.149") and rounds_to(eq["psi"], "1.1724")
    # independently: a root of the paper's eq. (9), r^3 - R^2 e^(2 k1 (r - kappa)) r + k/omega = 0, typed out here
    r = eq["r"]
    assert abs(r**3 - 4.0 * math.exp(2.0 * (r - 1.0)) * r + 0.5) < 1e-12
    assert eq["pursuer_radius"] == pytest.approx(2.0 * math.exp(r - 1.0), rel=1e-12)  # R* = R e^(k1 (r* - kappa))
    assert (eq["u"], eq["v"]) == pytest.approx((r * math.cos(eq["psi"]), r * math.sin(eq["psi"])), rel=1e-12)
    assert eq["kind"] == "stable" and eq["follower_kind"] == "stable" and eq["flock_kind"] == "stable"
    assert eq["rate"] > 0 and all(z.real < 0 for z in eq["eigenvalues"])
    # the table is exactly herdkit's theory
    ref = theory_report(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), 1.0)
    assert (eq["r"], eq["psi"], eq["kind"]) == (ref.equilibria[0].r, ref.equilibria[0].psi, ref.stabilities[0].kind)
    html = app.table.object
    assert "0.445793" in html and "1.17237" in html and "stable" in html


def test_herd_animation_is_the_simulated_flock_and_settles_at_the_equilibrium(paper_app):
    app = paper_app
    traj = app.trajectory
    assert traj.n_evaders == 5 and traj.status.value == "completed" and traj.t[-1] == pytest.approx(60.0)
    np.testing.assert_array_equal(traj.evaders[0], initial_flock(app.settings))
    assert math.hypot(*traj.evaders[0, 0]) == pytest.approx(1.0)  # the leader starts at radius kappa = 1
    assert np.all(np.hypot(*traj.evaders[0, 1:].T) < 1.0)  # the followers inside: the leader is the farthest
    assert app.player.end == len(traj.t) - 1
    app.frame.value = "turning frame (u, v)"
    app.player.value = 37
    uv = traj.positions("uv")
    np.testing.assert_allclose(app.src_now.data["x"], uv[37, :, 0])
    np.testing.assert_allclose(app.src_now.data["y"], uv[37, :, 1])
    # by t = 60 the leader is at the stable equilibrium (r*, psi*) = (0.4458, 1.1724) of the paper (above)
    app.player.value = app.player.end
    lead = np.array([app.src_now.data["x"][0], app.src_now.data["y"][0]])
    eq = app.equilibrium_rows[0]
    assert np.hypot(*(lead - [eq["u"], eq["v"]])) < 1e-3
    assert list(app.src_eq.data["x"]) == [eq["u"]]  # the equilibrium is marked in the turning frame ...
    app.frame.value = "fixed frame (x, y)"
    assert list(app.src_eq.data["x"]) == []  # ... and not in the fixed one, where it turns
    xy = traj.positions("xy")
    np.testing.assert_allclose(app.src_now.data["x"], xy[-1, :, 0])
    app.frame.value = "turning frame (u, v)"


def test_basin_map_is_herdkits_basin(paper_app):
    res = paper_app.basin_result
    ref = basin(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), "follower", kappa=1.0, psi0=0.0, grid=32, t_final=60.0)
    np.testing.assert_array_equal(res.labels, ref.labels)
    img = paper_app.src_basin.data["image"][0]
    np.testing.assert_array_equal(img, basin_classes(ref))
    assert res.extent == (-2.0, 2.0, -2.0, 2.0)
    assert f"{ref.fraction:.1%}" in paper_app.basin_legend.object


@pytest.mark.parametrize("changes, check", [
    # the circle law at omega = 1: (r_s2, psi_s2) = (0.2541, 1.4434), the paper's Fig 11 (tests/test_equilibria.py)
    (dict(k1=0.0, omega=1.0), lambda rows: rounds_to(rows[0]["r"], "0.2541") and rounds_to(rows[0]["psi"], "1.4434")
     and [r["kind"] for r in rows] == ["stable", "saddle"]),
    # omega = 5: r* = 0.2434, R* = 0.9385, the paper's Fig 6 (tests/test_equilibria.py)
    (dict(omega=5.0), lambda rows: len(rows) == 1 and rounds_to(rows[0]["r"], "0.2434")
     and rounds_to(rows[0]["pursuer_radius"], "0.9385")),
    # other laws: at least one equilibrium, each a zero of the model's field (checked below)
    (dict(law="saturated", v_max=0.8), lambda rows: len(rows) >= 1),
    (dict(law="exponential", length=0.5), lambda rows: len(rows) >= 1),
])
def test_moving_a_control_recomputes_the_views(changes, check):
    app = Explorer(Settings(grid=16, t_final=20.0, evaders=2))
    before = app.trajectory
    app.set(**changes)
    assert app.errors == {}, app.errors
    assert check(app.equilibrium_rows), app.equilibrium_rows
    assert app.trajectory is not before and app.basin_result is not None
    model = app.settings.model()
    for row in app.equilibrium_rows:  # each row is a rest point of a lone evader in the turning frame
        vel = model.field(np.array([[row["u"], row["v"]]]), app.settings.kappa)[0]
        assert np.max(np.abs(vel)) < 1e-9


def test_a_bad_setting_is_a_sentence_in_the_page_not_an_exception():
    app = Explorer(Settings(grid=16, t_final=20.0, evaders=2))
    app.set(kappa=2.0)  # the leader on the pursuer's start (R, 0) = (2, 0): the model is singular there
    assert set(app.errors) == {"herd", "basin"}
    for view in ("herd", "basin"):
        text = app.errors[view]
        assert "\n" not in text and len(re.split(r"(?<=[.!?])\s+(?=[A-Z])", text)) == 1
        assert "κ" in text and "kappa`" not in text  # the control's label, not the library's name
        assert "herdkit-error" in app.message[view].object
    assert app.trajectory is None and app.basin_result is None and app.src_now.data["x"] == []
    assert len(app.equilibrium_rows) == 1  # the equilibria still show (kappa = 2 has one)
    app.set(kappa=1.0)  # back: the messages go
    assert app.errors == {} and app.trajectory is not None and app.message["herd"].object == ""


def test_a_refused_control_state_keeps_the_last_views():
    app = Explorer(Settings(grid=16, t_final=20.0, evaders=2))
    shown = app.trajectory
    app.controls["seed"].value = -3  # a seed is never negative
    assert list(app.errors) == ["controls"] and "seed" in app.errors["controls"]
    assert app.trajectory is shown and app.settings.seed == 0


def test_noise_and_seed_drive_the_herd():
    app = Explorer(Settings(grid=16, t_final=10.0, evaders=3, noise=0.05, seed=4), basin=False)
    a = app.trajectory.evaders.copy()
    assert app.basin_result is None and "off" in app.basin_legend.object
    app.set(seed=5)
    b = app.trajectory.evaders
    assert not np.array_equal(a[-1], b[-1])  # another noise stream (and other followers)
    app.set(seed=4)
    np.testing.assert_array_equal(app.trajectory.evaders, a)  # the same seed, the same run
    assert a.shape[0] == 241  # MAX_FRAMES + 1 samples and app.trajectory.t[-1] == pytest.approx(10.0)


def test_changes_are_debounced_when_served():
    calls = []

    class Doc:  # a stand-in for the session's Bokeh document
        def __init__(self):
            self.pending = {}

        def add_timeout_callback(self, cb, ms):
            handle = object()
            self.pending[handle] = (cb, ms)
            return handle

        def remove_timeout_callback(self, handle):
            del self.pending[handle]

    app = Explorer(Settings(grid=16, t_final=10.0, evaders=2), debounce_ms=250)
    app._doc = doc = Doc()
    app.recompute = lambda: calls.append(app._settings_from_controls())
    app.controls["omega"].value = 3.0
    app.controls["R"].value = 2.5
    assert calls == [] and len(doc.pending) == 1  # the first change's timer was replaced by the second's
    (cb, ms), = doc.pending.values()
    assert ms == 250
    cb()
    assert len(calls) == 1 and (calls[0].omega, calls[0].R) == (3.0, 2.5)


# ----------------------------------------------------------------------------- the command line


def test_check_builds_the_page_once(capsys):
    assert main(["explore", "--check", "--grid", "16", "--t-final", "10", "--evaders", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("herdkit explore: the page builds: 1 equilibrium (stable), a 2-evader run to t = 10")
    assert "16 x 16 follower basin map" in out and "nothing served" in out


@pytest.mark.parametrize("argv, needle", [
    (["--R", "1"], "`--kappa` differ from `--R`"),  # kappa = 1 = R: the leader on the pursuer's start
    (["--grid", "500"], "`--grid` must be at most 128"),
    (["--evaders", "0"], "`--evaders` must be at least 1"),
    (["--t-final", "1000"], "`--t-final` must be at most 200"),
    (["--port", "70000"], "`--port` must be at most 65535"),
    (["--length", "2"], "`--length` does not apply"),
])
def test_check_refuses_bad_start_values_in_one_sentence(argv, needle, capsys):
    assert main(["explore", "--check", "--grid", "16", "--t-final", "10", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("herdkit explore: error: ") and needle in lines[0], lines


def test_without_panel_the_command_says_what_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "panel", None)  # import panel raises ImportError
    assert main(["explore", "--check"]) == 1
    assert capsys.readouterr().err == ('herdkit explore: error: the app needs Panel and Bokeh; install them with pip '
                                       'install "herdkit[explore]".\n')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_busy_port_is_refused_with_one_line(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        code = main(["explore", "--port", str(port), "--no-browser", "--grid", "16", "--t-final", "10"])
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err == (f"herdkit explore: error: port {port} on 127.0.0.1 is in use; pick another with "
                            f"`--port`.\n")
    assert "Traceback" not in captured.out + captured.err


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _render_in_chromium(url: str, profile, seconds: float = 30.0) -> dict:
    """Open ``url`` in headless Chromium driven over the DevTools protocol (tornado's websocket client).

    Waits until BokehJS has rendered the document's views, then returns ``views`` (Bokeh's root views),
    ``models`` (the page's Bokeh models) and ``errors`` (uncaught exceptions and console errors).
    """
    import asyncio
    import json

    from tornado.websocket import websocket_connect

    port = _free_port()
    proc = subprocess.Popen([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                             "--disable-background-networking", "--disable-component-update", "--disable-sync",
                             "--no-first-run", f"--user-data-dir={profile}", f"--remote-debugging-port={port}",
                             "--window-size=1400,1200", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    async def drive() -> dict:
        deadline = time.monotonic() + seconds
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=5) as resp:
                    page = next(t for t in json.load(resp) if t["type"] == "page")
                break
            except (OSError, StopIteration):
                assert time.monotonic() < deadline, "Chromium's DevTools did not answer"
                await asyncio.sleep(0.1)
        ws = await websocket_connect(page["webSocketDebuggerUrl"], max_message_size=2**26)
        errors: list[str] = []
        ids = iter(range(1, 10**6))

        async def call(method: str, **params) -> dict:
            me = next(ids)
            await ws.write_message(json.dumps({"id": me, "method": method, "params": params}))
            while True:
                msg = json.loads(await ws.read_message())
                if msg.get("method") == "Runtime.exceptionThrown":
                    d = msg["params"]["exceptionDetails"]
                    errors.append(str(d.get("exception", {}).get("description") or d.get("text"))[:300])
                elif msg.get("method") == "Runtime.consoleAPICalled" and msg["params"]["type"] == "error":
                    errors.append(str(msg["params"]["args"])[:300])
                if msg.get("id") == me:
                    return msg.get("result", {})

        async def value(expression: str):
            return (await call("Runtime.evaluate", expression=expression, returnByValue=True))["result"].get("value")

        await call("Runtime.enable")
        await call("Page.enable")
        await call("Page.navigate", url=url)
        views = -1
        while time.monotonic() < deadline:
            views = await value("window.Bokeh && Bokeh.index ? Object.keys(Bokeh.index).length : -1")
            if views > 0:
                break
            await asyncio.sleep(0.2)
        await asyncio.sleep(1.0)  # let the first updates arrive and render
        models = await value("window.Bokeh && Bokeh.documents.length ? Bokeh.documents[0].all_models.size : -1")
        ws.close()
        return {"views": views, "models": models, "errors": errors}

    try:
        return asyncio.run(drive())
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_served_page_answers_over_http_renders_in_chromium_and_ctrl_c_stops_it(tmp_path):
    # a required tool, not an optional one: the test fails (never skips) without it
    assert CHROMIUM is not None, "this test needs Debian's chromium: apt-get install chromium (.ci/run installs it)"
    port = _free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "herdkit", "explore", "--port", str(port), "--no-browser",
                             "--grid", "16", "--t-final", "10", "--evaders", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()  # blocks until the server listens (or the process ends)
        assert line.strip() == f"herdkit explore: serving http://127.0.0.1:{port}/ (Ctrl-C stops)", (
            line, proc.stderr.read() if proc.poll() is not None else "")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=60) as resp:
            status, page = resp.status, resp.read().decode()
        assert status == 200
        assert "<title>herdkit explore</title>" in page
        # the page in a browser: BokehJS renders the session's document, with no JavaScript error
        seen = _render_in_chromium(f"http://127.0.0.1:{port}/", tmp_path / "profile")
        assert seen["views"] > 0 and seen["models"] > 50, seen
        assert seen["errors"] == [], seen["errors"]
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert out.strip() == "herdkit explore: stopped."
    assert "Traceback" not in err and "ERROR" not in err, err


def test_a_served_session_recomputes_when_a_slider_is_released():
    """A real Bokeh server session: the client releases the ω slider, the session's Explorer recomputes."""
    import asyncio
    import threading

    import panel as pn
    import panel.models  # noqa: F401 - Panel's Bokeh models, so the client can read the page's document
    from bokeh.client import pull_session
    from bokeh.models import Slider

    from herdkit.explore._serve import session_factory

    apps, servers = [], []
    port = _free_port()

    def run():
        asyncio.set_event_loop(asyncio.new_event_loop())
        server = pn.serve({"/": session_factory(Settings(grid=16, t_final=10.0, evaders=2), on_session=apps.append)},
                          port=port, address="127.0.0.1", websocket_origin=[f"127.0.0.1:{port}"], show=False,
                          start=False, verbose=False)
        servers.append(server)
        server.start()
        server.io_loop.start()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30
        while not servers and time.monotonic() < deadline:
            time.sleep(0.05)
        client = pull_session(url=f"http://127.0.0.1:{port}/")
        (app,) = apps
        assert rounds_to(app.equilibrium_rows[0]["r"], "0.4458")  # omega = 2 (the paper's Fig 5)
        omega = next(m for m in client.document.select({"type": Slider}) if m.title.startswith("ω"))
        # what BokehJS sends when the slider is released (the session's sliders are throttled)
        omega._property_values["value_throttled"] = 5.0
        omega.trigger("value_throttled", 2.0, 5.0)
        deadline = time.monotonic() + 30
        def basin_omega():
            return None if app.basin_result is None else app.basin_result.params.omega

        while basin_omega() != 5.0 and time.monotonic() < deadline:
            client.request_server_info()  # runs the client's loop, which sends the change
            time.sleep(0.1)
        assert app.settings.omega == 5.0 and app.errors == {}
        assert rounds_to(app.equilibrium_rows[0]["r"], "0.2434")  # omega = 5: the paper's Fig 6
        assert basin_omega() == 5.0  # the basin map follows (computed right after the other views)
        assert app.trajectory.model.omega == 5.0
        client.close()
    finally:
        if servers:
            loop = servers[0].io_loop
            loop.add_callback(servers[0].stop)
            loop.add_callback(loop.stop)
        thread.join(timeout=10)


def test_settings_validation_names_the_setting():
    with pytest.raises(ValueError, match="`grid` must be at most 128"):
        Settings(grid=129)
    with pytest.raises(ValueError, match="`law` must be one of"):
        Settings(law="custom")
    # the browser holds numbers as doubles: 2^53 + 1 would show (and come back) as 2^53 (accepted before)
    Settings(seed=2**53 - 1)
    with pytest.raises(ValueError, match="`seed` must be at most 9007199254740991"):
        Settings(seed=2**53 + 1)
    with pytest.raises(ValueError, match="`omega` must be positive"):
        Settings(omega=float("nan"))
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="`t_final` must be at most 200"):
        Settings(t_final=1e300)
    assert time.perf_counter() - t0 < 1.0


def test_a_run_that_needs_more_than_the_step_budget_stops_there(monkeypatch):
    # a pursuer circle of radius 0.2 about a leader at 4, turning at omega = 10, to t = 200: the integrator needs far
    # more than HERD_MAX_STEPS = 20 000 steps (unbounded, this run took 40 s; bounded about 9 s). The same rule with
    # a budget of 500 steps, cheaply: it stops with status max_steps before t_final, with and without noise.
    import herdkit.explore._compute as C
    from herdkit import Status

    assert C.HERD_MAX_STEPS == 20_000
    monkeypatch.setattr(C, "HERD_MAX_STEPS", 500)
    for noise in (0.0, 0.01):
        tr = C.compute_herd(C.Settings(kappa=4.0, R=0.2, evaders=1, omega=10.0, t_final=200.0, noise=noise))
        assert tr.status == Status.MAX_STEPS and tr.t[-1] < 200.0
    monkeypatch.undo()
    ok = C.compute_herd(C.Settings())  # the worked example finishes within the budget
    assert ok.status == Status.COMPLETED and ok.t[-1] == 60.0
