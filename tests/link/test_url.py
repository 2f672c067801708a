import pytest

from companion.link.url import ConnectionStringError, Endpoint, parse_url


@pytest.mark.parametrize(
    ("url", "expected"),
    [
        ("udpin://0.0.0.0:14540", Endpoint("udpin", "0.0.0.0", 14540)),
        ("udpin://:14541", Endpoint("udpin", "0.0.0.0", 14541)),
        ("udpout://127.0.0.1:14580", Endpoint("udpout", "127.0.0.1", 14580)),
        ("tcp://localhost:5760", Endpoint("tcp", "localhost", 5760)),
        ("serial:///dev/ttyAMA0:921600", Endpoint("serial", device="/dev/ttyAMA0", baud=921600)),
        ("serial:///dev/ttyUSB0", Endpoint("serial", device="/dev/ttyUSB0", baud=57600)),
        ("memory://sim1", Endpoint("memory", host="sim1")),
    ],
)
def test_parse_good(url: str, expected: Endpoint) -> None:
    assert parse_url(url) == expected


@pytest.mark.parametrize(
    ("url", "fragment"),
    [
        ("127.0.0.1:14540", "scheme"),
        ("udp://1.2.3.4:5", "unknown scheme"),
        ("udpout://127.0.0.1:port", "not a number"),
        ("udpout://127.0.0.1:70000", "outside"),
        ("tcp://:5760", "missing host"),
        ("serial:///dev/ttyS0:abc", "baud"),
        ("serial://ttyS0:57600", "not a path"),
        ("udpout://127.0.0.1", "host:port"),
    ],
)
def test_parse_bad_names_the_problem(url: str, fragment: str) -> None:
    with pytest.raises(ConnectionStringError, match=fragment):
        parse_url(url)
