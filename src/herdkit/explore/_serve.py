"""Serving the app on 127.0.0.1 with Panel's Bokeh server (one Explorer per browser session)."""

from __future__ import annotations

import errno
import sys
from typing import Callable

from ._compute import Settings

__all__ = ["serve", "DEFAULT_PORT", "check_port", "PortInUse", "session_factory"]

DEFAULT_PORT = 5006
"""The port ``herdkit explore`` serves on unless given ``--port`` (Bokeh's usual one)."""
ADDRESS = "127.0.0.1"
"""The app is served on the loopback interface only: other machines cannot reach it."""


class PortInUse(ValueError):
    """The port is taken (or may not be opened): one sentence naming ``port``."""


def check_port(port) -> int:
    """``port`` as an int in 1..65535 (ValueError/TypeError naming `port` otherwise)."""
    from .._validate import integer

    return integer("port", port, minimum=1, maximum=65535, what=" (a TCP port)")


def session_factory(settings: Settings | None = None, *, basin: bool = True,
                    on_session: Callable[[object], None] | None = None) -> Callable[[], object]:
    """What the server calls for each new browser session: a fresh :class:`~herdkit.explore.Explorer` at
    ``settings`` (its sliders throttled: they report their value when released), its page returned.
    ``on_session`` is called with each Explorer made."""
    start_settings = Settings() if settings is None else settings

    def session():
        import panel as pn

        from ._app import Explorer

        pn.config.throttled = True  # sliders report their value when released, not while dragged
        app = Explorer(start_settings, basin=basin)
        if on_session is not None:
            on_session(app)
        return app.layout

    return session


def serve(settings: Settings | None = None, *, port: int = DEFAULT_PORT, show: bool = True, basin: bool = True,
          on_ready: Callable[[str], None] | None = None) -> None:
    """Serve the app at http://127.0.0.1:port/ until Ctrl-C (SIGINT) or SIGTERM stops the server.

    Each browser session gets its own :class:`~herdkit.explore.Explorer` started at ``settings``.
    ``show`` opens the page in the default browser; ``on_ready`` is called with the URL once the
    server listens. A port already in use (or one that may not be opened) raises :class:`PortInUse`
    with one sentence.
    """
    import signal

    import panel as pn

    from ._app import TITLE

    port = check_port(port)
    # the handlers before Panel installs its own: restored when the server stops
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server = pn.serve({"/": session_factory(settings, basin=basin)}, port=port, address=ADDRESS,
                          websocket_origin=[f"{ADDRESS}:{port}", f"localhost:{port}"], show=False, start=False,
                          title=TITLE, verbose=False)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise PortInUse(f"port {port} on {ADDRESS} is in use; pick another with `port`.") from None
        if exc.errno in (errno.EACCES, errno.EPERM):
            raise PortInUse(f"port {port} on {ADDRESS} may not be opened by this user (ports below 1024 need "
                            f"privileges); pick another with `port`.") from None
        raise PortInUse(f"port {port} on {ADDRESS} cannot be opened ({exc.strerror}); pick another with "
                        f"`port`.") from None
    url = f"http://{ADDRESS}:{port}/"

    def stop(*_):
        server.io_loop.asyncio_loop.call_soon_threadsafe(server.io_loop.stop)

    try:
        for sig in previous:
            signal.signal(sig, stop)
    except ValueError:  # not the main thread: whoever started the thread stops the server
        previous = {}
    try:
        server.start()
        if show:
            server.io_loop.add_callback(lambda: server.show("/"))
        if on_ready is not None:
            on_ready(url)
        server.io_loop.start()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        try:
            server.stop()
        except Exception:  # noqa: BLE001 - stopping a server that is already stopping
            pass
        sys.stdout.flush()
