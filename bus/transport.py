"""Opening a python-can bus the python-can way.

Precedence (python-can's own conventions): explicit ``interface``/``channel`` arguments, then
python-can's configuration (``CAN_INTERFACE``, ``CAN_CHANNEL``, ``CAN_BITRATE``, ``CAN_CONFIG``
environment variables, ``~/can.conf`` / ``./can.ini`` with an optional ``context`` section),
then the default: the in-process ``lockstep`` interface on channel ``adcs``.

Anything python-can supports works: ``virtual``, ``lockstep`` (in one process), ``socketcand``
to a hub on 127.0.0.1 between processes, ``socketcan`` on can0 or any adapter for hardware in
the loop. ``udp_multicast`` is refused unless ``ADCS_ALLOW_UDP_MULTICAST=1`` says we run inside a
loopback-only network namespace (docs/design.md: in the host namespace it leaves through the LAN).
"""
from __future__ import annotations

import errno
import os
import select
import socket
import time
from typing import Any

import can

DEFAULT_INTERFACE = "lockstep"
DEFAULT_CHANNEL = "adcs"
CONNECT_TIMEOUT_S = 3.0         # socketcand: how long a server may take to accept before we say it is absent


class BusOpenError(ValueError):
    """A bus that cannot be opened as configured; the message names the setting and what is expected."""


def bus_config(interface: str | None = None, channel: Any = None, context: str | None = None,
               **kwargs: Any) -> dict[str, Any]:
    """The configuration a bus would be opened with (resolved, not opened)."""
    config: dict[str, Any] = {}
    if interface is None:
        try:
            config = dict(can.util.load_config(context=context))
        except can.CanInterfaceNotImplementedError:
            config = {}
    if interface is not None:
        config["interface"] = interface
    config.setdefault("interface", DEFAULT_INTERFACE)
    if channel is not None:
        config["channel"] = channel
    config.setdefault("channel", DEFAULT_CHANNEL)
    config.update(kwargs)
    if config["interface"] == "udp_multicast" and os.environ.get("ADCS_ALLOW_UDP_MULTICAST") != "1":
        raise BusOpenError("interface udp_multicast leaves through the LAN in the host network namespace; "
                           "use it only in a loopback-only namespace and set ADCS_ALLOW_UDP_MULTICAST=1")
    if config["interface"] == "socketcand" and not ("host" in config and "port" in config):
        raise BusOpenError(f"interface socketcand (channel {config['channel']}) needs a server host and port; "
                           "expected --host/--port (adcs fsw|plant) or CAN_CONFIG='{\"host\": \"127.0.0.1\", "
                           "\"port\": 29536}'")
    return config


def model_options(interface: str, bus: dict) -> dict[str, Any]:
    """The arbitration model's arguments for ``interface`` from a scenario's [bus] section
    (bitrate, arbitration, tx_backlog_frames): only the in-process ``lockstep`` bus models
    it (bus/arbitration.py); the hub has its own options; other interfaces get nothing."""
    if interface != "lockstep" or not bus.get("arbitration", True):
        return {}
    return {"bitrate": bus["bitrate"], "arbitration": True, "tx_backlog_frames": bus["tx_backlog_frames"]}


def _probe_server(host: str, port: int, timeout: float) -> None:
    """Fail fast, naming the address, when no socketcand server accepts on ``host:port``.

    python-can's client retries for 10 s in a busy loop and then raises a bare TimeoutError; a
    server that is starting is given ``timeout`` s here, with pauses between attempts.
    """
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, int(port)), timeout=max(0.1, timeout)):
                return
        except (OSError, ValueError, OverflowError) as exc:
            if time.monotonic() >= deadline or not isinstance(exc, ConnectionRefusedError):
                reason = getattr(exc, "strerror", None) or str(exc)
                raise BusOpenError(f"interface socketcand: no server at {host}:{port} ({reason}); expected a "
                                   f"running hub (`adcs bus hub --port {port}`) or socketcand daemon") from None
        time.sleep(0.1)


def open_bus(interface: str | None = None, channel: Any = None, context: str | None = None,
             **kwargs: Any) -> can.BusABC:
    """A python-can bus chosen by arguments, python-can configuration, or the default.

    Raises BusOpenError (a ValueError) naming the interface and channel when python-can cannot
    open it: an unknown interface, a missing device, no server, missing settings.
    """
    config = bus_config(interface, channel, context, **kwargs)
    name, chan = config["interface"], config["channel"]
    if name == "socketcand":
        _probe_server(config["host"], config["port"], CONNECT_TIMEOUT_S)
    try:
        return can.Bus(**config)
    except can.CanInterfaceNotImplementedError as exc:
        if name not in can.interfaces.VALID_INTERFACES:
            raise BusOpenError(f"interface {name!r} is not a python-can interface; expected one of "
                               f"{', '.join(sorted(can.interfaces.VALID_INTERFACES))}") from None
        raise BusOpenError(f"interface {name} (channel {chan}) is not available here: {exc}") from None
    except OSError as exc:
        what = exc.strerror or str(exc)
        if exc.errno in (errno.ENODEV, errno.ENXIO, errno.EAFNOSUPPORT, errno.ENOENT):
            what += "; expected an existing CAN device (`ip link show type can` or vcan)"
        raise BusOpenError(f"interface {name}, channel {chan}: cannot open: {what}") from None
    except (can.CanError, TimeoutError, TypeError, ValueError) as exc:
        raise BusOpenError(f"interface {name}, channel {chan}: cannot open: {exc}") from None


POLL_FALLBACK_S = 0.0002        # sleep when a bus offers nothing to wait on (no file descriptor)


def _waitable(bus: can.BusABC):
    try:
        return bus.fileno()
    except (NotImplementedError, AttributeError):
        pass
    # python-can's socketcand client keeps its TCP socket private and has no fileno()
    return getattr(bus, "_SocketCanDaemonBus__socket", None)


def wait_readable(buses, timeout: float) -> None:
    """Block until one of ``buses`` may have input, or ``timeout`` s passed.

    Call it only after every bus was read empty (``recv(0)`` until None): frames a client has
    already buffered do not make its socket readable.
    """
    fds = [fd for fd in map(_waitable, buses) if fd is not None]
    if len(fds) < len(buses) or not fds:
        time.sleep(min(timeout, POLL_FALLBACK_S))
        return
    select.select(fds, [], [], timeout)
