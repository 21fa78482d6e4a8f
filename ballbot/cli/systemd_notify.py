"""Telling systemd how the service is doing: sd_notify's datagrams, written by hand.

Under ``Type=notify`` systemd sets ``$NOTIFY_SOCKET`` (a path, or ``@name`` for an abstract
socket) and, with ``WatchdogSec=``, ``$WATCHDOG_USEC`` (and ``$WATCHDOG_PID``, the process it
watches). The protocol is one datagram per message, ``KEY=VALUE`` lines, over an AF_UNIX
socket (sd_notify(3)): ``READY=1`` when started, ``WATCHDOG=1`` to say the loop is alive,
``STOPPING=1`` on the way out. Outside systemd nothing is set and nothing is sent. A failed
send (no socket there, its queue full) is counted, never raised and never waited on: the
control loop does not stop for systemd's sake.
"""

from __future__ import annotations

import contextlib
import math
import os
import socket
from collections import Counter
from collections.abc import Mapping

WATCHDOG_FEEDS_PER_PERIOD = 4  # sd_watchdog_enabled(3) advises feeding at half; we do twice that


class SystemdNotifier:
    """Sends sd_notify messages to ``address`` (None: nowhere), and feeds the watchdog.

    Args:
        address: the notify socket's path (a NUL first for an abstract one); None: not under
            systemd.
        watchdog_s: the service's watchdog period (None: no watchdog).
    """

    def __init__(self, address: str | None, watchdog_s: float | None = None) -> None:
        self.address = address
        self.watchdog_s = watchdog_s
        self.sent: Counter[str] = Counter()  # messages sent, by text (READY=1: 1, ...)
        self.failures = 0
        self._socket: socket.socket | None = None
        self._next_feed_s = -math.inf

    @classmethod
    def from_environ(cls, environ: Mapping[str, str] | None = None) -> SystemdNotifier:
        """The notifier systemd asks for in the environment (none outside systemd)."""
        env = os.environ if environ is None else environ
        address = env.get("NOTIFY_SOCKET") or None
        if address is not None and address.startswith("@"):
            address = "\0" + address[1:]
        watchdog_s = None
        pid = env.get("WATCHDOG_PID")
        if pid is None or pid == str(os.getpid()):  # else the watchdog is another process's
            with contextlib.suppress(ValueError):
                usec = int(env.get("WATCHDOG_USEC", ""))
                watchdog_s = usec / 1e6 if usec > 0 else None
        return cls(address, watchdog_s)

    def notify(self, state: str) -> None:
        """Send one message (``READY=1``, ``STOPPING=1``, ``STATUS=...``)."""
        if self.address is None:
            return
        try:
            if self._socket is None:
                self._socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
                self._socket.setblocking(False)  # a reader that stalls never stalls the loop
            self._socket.sendto(state.encode(), self.address)
            self.sent[state] += 1
        except OSError:
            self.failures += 1

    def feed_watchdog(self, now_s: float) -> None:
        """``WATCHDOG=1`` if a feed is due at ``now_s`` (the loop calls this every poll)."""
        if self.watchdog_s is None or now_s < self._next_feed_s:
            return
        self._next_feed_s = now_s + self.watchdog_s / WATCHDOG_FEEDS_PER_PERIOD
        self.notify("WATCHDOG=1")

    def close(self) -> None:
        """Close the socket (safe to call twice)."""
        if self._socket is not None:
            self._socket.close()
            self._socket = None
