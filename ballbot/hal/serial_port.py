"""Opening the base controller's serial port: the typed errors, each naming the port and the fix.

Used by ``SerialRobot`` (which re-exports the errors) and by ``ballbot robot check``.
"""

from __future__ import annotations

import errno
import os
import stat

import serial


class SerialLinkError(ConnectionError):
    """The serial link to the base controller could not be set up."""


class PortNotFound(SerialLinkError):
    """The serial port does not exist."""


class PortBusy(SerialLinkError):
    """Another process holds the serial port."""


class PortNotPermitted(SerialLinkError):
    """This user may not open the serial port."""


class NotASerialPort(SerialLinkError):
    """The path names something that is not a serial port: a directory, a file, a non-tty."""


class HandshakeFailed(SerialLinkError):
    """The device on the port never answered HELLO."""


class ProtocolVersionMismatch(SerialLinkError):
    """The firmware speaks another protocol version."""


def check_port_kind(path: str) -> None:
    """Refuse, by name, a path that cannot be a serial port before pyserial tries it."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise PortNotFound(
            f"serial port {path} does not exist (is the base controller connected? see ls "
            "/dev/tty*)"
        ) from None
    except OSError as error:
        raise SerialLinkError(f"cannot look at serial port {path}: {error.strerror}") from None
    if stat.S_ISDIR(mode):
        raise NotASerialPort(f"{path} is a directory, not a serial port (e.g. /dev/ttyO3)")
    if stat.S_ISREG(mode):
        raise NotASerialPort(f"{path} is a regular file, not a serial port (e.g. /dev/ttyO3)")


def open_error(path: str, error: serial.SerialException) -> SerialLinkError:
    """The typed error for pyserial's failure to open ``path``."""
    code = getattr(error, "errno", None)
    if code == errno.ENOENT:
        return PortNotFound(f"serial port {path} vanished while opening it (unplugged?)")
    if code == errno.EACCES:
        return PortNotPermitted(
            f"serial port {path} is not permitted to this user; add the user to the dialout group "
            "(deploy/ has the udev rule)"
        )
    if code in (errno.EBUSY, errno.EAGAIN) or "lock" in str(error):
        return PortBusy(f"serial port {path} is busy ({error}); is another program using it?")
    if code == errno.ENOTTY or "Inappropriate ioctl" in str(error):
        return NotASerialPort(f"{path} is not a terminal device, so not a serial port")
    return SerialLinkError(f"cannot open serial port {path}: {error}")
