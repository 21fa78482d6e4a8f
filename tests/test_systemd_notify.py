"""sd_notify by hand: where systemd says to send, what is sent, a watchdog fed at its rate."""

from __future__ import annotations

import os
import socket

import pytest

from ballbot.cli.systemd_notify import WATCHDOG_FEEDS_PER_PERIOD, SystemdNotifier


@pytest.fixture
def listener(tmp_path):
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(str(tmp_path / "notify"))
    sock.settimeout(5.0)  # a guard: the datagrams are there at once
    yield sock
    sock.close()


def test_the_environment_names_the_socket_and_the_watchdog():
    pid = str(os.getpid())
    env = {"NOTIFY_SOCKET": "@ballbot", "WATCHDOG_USEC": "5000000", "WATCHDOG_PID": pid}
    notifier = SystemdNotifier.from_environ(env)
    assert notifier.address == "\0ballbot" and notifier.watchdog_s == 5.0


@pytest.mark.parametrize(
    "env",
    [
        {},
        {"WATCHDOG_USEC": "0"},
        {"WATCHDOG_USEC": "soon"},
        {"WATCHDOG_USEC": "5", "WATCHDOG_PID": "1"},
    ],
    ids=["none", "zero", "not a number", "another process's"],
)
def test_no_watchdog_unless_it_is_ours(env):
    assert SystemdNotifier.from_environ({"NOTIFY_SOCKET": "/run/x", **env}).watchdog_s is None


def test_outside_systemd_nothing_is_sent():
    notifier = SystemdNotifier.from_environ({})
    notifier.notify("READY=1")
    notifier.feed_watchdog(0.0)
    assert notifier.address is None and not notifier.sent and notifier.failures == 0


def test_messages_arrive_as_datagrams_and_the_watchdog_is_fed_at_its_rate(tmp_path, listener):
    notifier = SystemdNotifier(str(tmp_path / "notify"), watchdog_s=1.0)
    notifier.notify("READY=1")
    step_s = 0.01
    for k in range(100):  # one second of loop polls
        notifier.feed_watchdog(k * step_s)
    notifier.notify("STOPPING=1")
    notifier.close()
    said = [listener.recv(64).decode() for _ in range(2 + WATCHDOG_FEEDS_PER_PERIOD)]
    assert said == ["READY=1", *["WATCHDOG=1"] * WATCHDOG_FEEDS_PER_PERIOD, "STOPPING=1"]
    assert notifier.sent["WATCHDOG=1"] == WATCHDOG_FEEDS_PER_PERIOD


def test_a_socket_nobody_listens_on_is_counted_not_raised(tmp_path):
    notifier = SystemdNotifier(str(tmp_path / "nobody"))
    notifier.notify("READY=1")
    assert notifier.failures == 1 and not notifier.sent


def test_a_reader_that_stalls_never_blocks_the_sender(tmp_path, listener):
    notifier = SystemdNotifier(str(tmp_path / "notify"))
    for _ in range(5000):  # far more than a datagram queue holds
        notifier.notify("WATCHDOG=1")
    assert notifier.failures > 0 and notifier.sent["WATCHDOG=1"] + notifier.failures == 5000
