"""``quadcosim app``: the study as a web page, served on 127.0.0.1.

Choose an experiment, move a parameter's slider, and the loop of Fig. 2 runs again and its panels redraw;
pin a run to compare the next ones with it; take a setting away as an SSV, a CSV or a command line.  Dash
(``pip install 'quadcosim[app]'``) serves it; `session` runs it, `plots` draws it, `page` lays it out.
"""

from __future__ import annotations

import logging
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from ..engine.errors import ConfigurationError

#: Dash's own port, which its users know.
DEFAULT_PORT = 8050
#: The only address the page is served on: it runs FMUs on this machine, for this machine's user.
HOST = "127.0.0.1"


def native_by_default() -> bool:
    """Whether the page runs the native FMUs unless told: where a C compiler can build them."""
    from ...fmus.native.build import COMPILER

    return shutil.which(COMPILER) is not None


def serve(systems: Sequence[Path] = (), port: int = DEFAULT_PORT, native: bool | None = None) -> None:
    """Serve the page on `HOST`:``port`` (0: a free port) until interrupted, printing its address first.

    ``systems``: a user's SSVs and archives, whose experiments join the shipped ones.  ``native``: run the
    native FMUs (None: where a compiler builds them, else the pythonfmu FMUs).
    """
    try:
        from werkzeug.serving import make_server

        from .page import make_app
    except ImportError as error:
        raise ConfigurationError(f"quadcosim app needs Dash ({error.name} is not installed): "
                                 "pip install 'quadcosim[app]'") from None
    from .session import Session

    if not 0 <= port <= 65535:
        raise ConfigurationError(f"port {port} is not a TCP port (0 to 65535; 0 picks a free one)")
    session = Session(native_by_default() if native is None else native, systems)
    app = make_app(session)
    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # no line per request
    try:
        server = make_server(HOST, port, app.server, threaded=True)
    except OSError as error:
        raise ConfigurationError(f"cannot serve on {HOST}:{port}: {error.strerror or error}") from None
    fmus = "native" if session.native else "pythonfmu"
    try:
        print(f"quadcosim app: http://{HOST}:{server.server_port}/ ({len(session.experiments)} experiments, {fmus} "
              "FMUs; Ctrl-C stops it)", flush=True)
        server.serve_forever()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (the command line's): the way a server is stopped
        pass  # (werkzeug's loop ends on it by itself, but not before the loop has started)
    finally:
        server.server_close()
        session.close()
    print("quadcosim app: stopped", file=sys.stderr)
