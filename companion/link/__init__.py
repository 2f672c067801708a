"""MAVLink links: connection strings -> asyncio transports -> MAVLink 2 codec and routing."""

from companion.link.mavlink_link import (
    MAV_COMP_ID_ONBOARD_COMPUTER,
    LinkStats,
    MavLink,
    RemoteSystem,
    connect,
)
from companion.link.tlog import TlogWriter
from companion.link.transports import (
    FaultyTransport,
    MemoryTransport,
    SerialTransport,
    TcpTransport,
    Transport,
    TransportError,
    UdpTransport,
    make_transport,
)
from companion.link.url import ConnectionStringError, Endpoint, parse_url

__all__ = [
    "MAV_COMP_ID_ONBOARD_COMPUTER",
    "ConnectionStringError",
    "Endpoint",
    "FaultyTransport",
    "LinkStats",
    "MavLink",
    "MemoryTransport",
    "RemoteSystem",
    "SerialTransport",
    "TcpTransport",
    "TlogWriter",
    "Transport",
    "TransportError",
    "UdpTransport",
    "connect",
    "make_transport",
    "parse_url",
]
