"""``suspensionlab lab``: serve the page (Panel's Bokeh server, on Tornado) on this machine."""

from __future__ import annotations

import importlib.util
import ipaddress
import socket
import sys
import webbrowser
from collections.abc import Callable

from .page import build

__all__ = ["EXTRA_MISSING", "missing_extra", "serve", "is_local"]

#: the one line ``suspensionlab lab`` prints without the web extra
EXTRA_MISSING = ('the lab needs its web extra (Panel, Bokeh): pip install "suspensionlab[lab]"')
_NEEDS = ("panel", "bokeh")


def missing_extra() -> str | None:
    """The one-line refusal when the ``lab`` extra is not installed, else None."""
    if any(importlib.util.find_spec(m) is None for m in _NEEDS):
        return EXTRA_MISSING
    return None


def is_local(host: str) -> bool:
    """Whether ``host`` is a loopback address (or ``localhost``).

    Parameters
    ----------
    host : str
        The address the server binds to.
    """
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def serve(host: str = "127.0.0.1", port: int = 0, open_browser: bool = False,
          say: Callable[[str], None] = print, warn: Callable[[str], None] | None = None) -> None:
    """Serve the lab until interrupted; print its address first.

    Parameters
    ----------
    host : str
        The address to bind (default loopback only; anything else is reachable from the
        network, and the lab has no authentication: a warning says so).
    port : int
        The port, 0 for a free one (the address printed has the real one).
    open_browser : bool
        Open the page in the default browser.
    say, warn : callable(str)
        Where the address and the warning go (default: stdout, stderr).
    """
    import panel as pn

    warn = warn or (lambda m: print(m, file=sys.stderr))
    if not is_local(host):
        warn(f"warning: the lab listens on {host}, reachable from the network, and has no "
             "authentication: anyone who reaches it can run work on this machine")
    if port == 0:  # a free port, so that the address printed is the real one
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
            s.bind((host, 0))
            port = s.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    origins = [f"{shown}:{port}"] + ([f"localhost:{port}", f"127.0.0.1:{port}"]
                                     if is_local(host) else [])
    server = pn.serve({"/": build}, address=host, port=port, show=False, start=False,
                      websocket_origin=origins, title="suspensionlab lab",
                      websocket_max_message_size=8 * 2**20, verbose=False)
    server.start()
    url = f"http://{shown}:{port}/"
    say(f"suspensionlab lab: {url} (Ctrl-C stops it)")
    sys.stdout.flush()
    if open_browser:
        webbrowser.open(url)
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
