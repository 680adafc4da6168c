"""The child processes of the Ctrl-C tests start with Ctrl-C at its default.

A shell that starts a job in the background without job control (``cmd &``
in a script, ``nohup``) sets SIGINT to *ignored*, and a child inherits that
across ``exec``: Python then installs no KeyboardInterrupt handler and the
tests would measure the launcher, not the package."""

from __future__ import annotations

import signal


def default_sigint() -> None:
    """``preexec_fn`` of the children: SIGINT back to its default action."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
