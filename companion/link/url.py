"""Connection strings as the MAVLink ecosystem writes them (MAVSDK style).

``udpin://0.0.0.0:14540`` listens, ``udpout://127.0.0.1:14580`` sends to a fixed peer,
``tcp://host:5760`` connects out, ``serial:///dev/ttyAMA0:921600`` opens a UART, and
``memory://name`` names one end of an in-memory pair (lockstep simulation).
"""

from __future__ import annotations

from dataclasses import dataclass

SCHEMES = ("udpin", "udpout", "tcp", "serial", "memory")


class ConnectionStringError(ValueError):
    """A connection string that cannot be understood; the message says which part."""


@dataclass(frozen=True)
class Endpoint:
    scheme: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial://{self.device}:{self.baud}"
        if self.scheme == "memory":
            return f"memory://{self.host}"
        return f"{self.scheme}://{self.host}:{self.port}"


def _port(text: str, url: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise ConnectionStringError(f"{url!r}: port {text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise ConnectionStringError(f"{url!r}: port {port} is outside 0..65535")
    return port


def parse_url(url: str) -> Endpoint:
    """Parse a connection string into an Endpoint, or raise ConnectionStringError."""
    if "://" not in url:
        raise ConnectionStringError(
            f"{url!r}: expected scheme://..., one of {', '.join(s + '://' for s in SCHEMES)}"
        )
    scheme, rest = url.split("://", 1)
    scheme = scheme.lower()
    if scheme not in SCHEMES:
        raise ConnectionStringError(f"{url!r}: unknown scheme {scheme!r}; use one of {SCHEMES}")
    if scheme == "memory":
        if not rest:
            raise ConnectionStringError(f"{url!r}: memory:// needs a name")
        return Endpoint("memory", host=rest)
    if scheme == "serial":
        device, sep, baud_text = rest.rpartition(":")
        if not sep or not device:
            device, baud_text = rest, "57600"
        if not device.startswith("/") and not device.upper().startswith("COM"):
            raise ConnectionStringError(f"{url!r}: serial device {device!r} is not a path")
        try:
            baud = int(baud_text)
        except ValueError:
            raise ConnectionStringError(
                f"{url!r}: baud rate {baud_text!r} is not a number"
            ) from None
        if baud <= 0:
            raise ConnectionStringError(f"{url!r}: baud rate must be positive")
        return Endpoint("serial", device=device, baud=baud)
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise ConnectionStringError(f"{url!r}: expected host:port after {scheme}://")
    host = host.strip("[]")
    if scheme == "udpin" and not host:
        host = "0.0.0.0"
    if not host:
        raise ConnectionStringError(f"{url!r}: missing host")
    return Endpoint(scheme, host=host, port=_port(port_text, url))
