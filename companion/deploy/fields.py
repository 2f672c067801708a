"""Strict patterns and per-format quoting for every value a bundle writes into another
program's file (systemd unit, EnvironmentFile, mavlink-router config, shell script).

Two layers, on purpose: ``check_*`` functions reject a fleet value that is not a plain path,
user name, device, address or host name (``deploy check`` reports it, naming the field); the
``*_quote`` / ``*_value`` functions then refuse or quote anything at write time, so a value that
reached a renderer some other way still cannot add a line, a section or an argument.
"""

from __future__ import annotations

import ipaddress
import re
import unicodedata

# A path: absolute, plain characters only (no space, quote, '$', '%', '\\', ';', control
# characters), no empty, '.' or '..' component. systemd expands '%' specifiers and '$'
# variables, mavlink-router has no quoting, and a shell word must stay one word.
_PATH_PART = re.compile(r"^[A-Za-z0-9._+-]+$")
MAX_PATH = 255
# useradd's default NAME_REGEX, without the trailing '$' machine-account form.
USER_RE = re.compile(r"^[a-z_][a-z0-9_-]{0,31}$")
HOSTNAME_RE = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")
# a Linux network interface name (IFNAMSIZ 16 incl. NUL; no '/', no whitespace)
INTERFACE_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,14}$")
# what may be written bare (unquoted) into an EnvironmentFile or a shell word
_BARE = re.compile(r"^[A-Za-z0-9_./:,@+=-]*$")


def control_chars(text: str) -> list[str]:
    """The control/format/line-separator characters in ``text``, as U+XXXX names.

    Covers C0/C1 controls (newline, CR, NUL, ESC, NEL), DEL, and Unicode line/paragraph
    separators and format characters (U+2028, U+202E ...), which some readers treat as breaks.
    """
    bad = []
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            bad.append(f"U+{ord(ch):04X}")
    return sorted(set(bad))


def check_path(value: str) -> str | None:
    """Why ``value`` is not a safe absolute path (None: it is)."""
    if not value.startswith("/"):
        return f"{value!r} must be an absolute path (start with '/')"
    if len(value) > MAX_PATH:
        return f"path is {len(value)} characters, at most {MAX_PATH}"
    parts = value[1:].split("/")
    if value != "/" and value.endswith("/"):
        parts = parts[:-1]
    for part in parts:
        if part in ("", ".", ".."):
            return f"{value!r} has an empty, '.' or '..' component"
        if not _PATH_PART.match(part):
            return (
                f"{value!r} has a character outside A-Z a-z 0-9 . _ + - / "
                "(no spaces, quotes, '$', '%', '\\' or control characters)"
            )
    return None


def check_device(value: str) -> str | None:
    """Why ``value`` is not a plain /dev path (None: it is). ':' is allowed (by-path names)."""
    if not value.startswith("/dev/"):
        return f"{value!r} is not a /dev path"
    why = check_path(value.replace(":", "_"))
    return why.replace(value.replace(":", "_"), value) if why else None


def check_user(value: str, allow_root: bool) -> str | None:
    if not USER_RE.match(value):
        return f"{value!r} is not a valid user name (lower-case letters, digits, '_', '-')"
    if value == "root" and not allow_root:
        return (
            "the agent must not run as root (it reads the network); use a service user, "
            "or set fleet.allow_root: true if you really mean it"
        )
    return None


def check_hostname(value: str) -> str | None:
    return None if HOSTNAME_RE.match(value) else f"{value!r} is not a valid host name"


def check_name(value: str) -> str | None:
    if NAME_RE.match(value):
        return None
    return f"{value!r} must be 1-64 of A-Z a-z 0-9 . _ - (starting with a letter or digit)"


def check_interface(value: str) -> str | None:
    if INTERFACE_RE.match(value):
        return None
    return f"{value!r} is not a network interface name (like wlan0, eth0, mesh0)"


def check_unicast_ip(value: str) -> str | None:
    """A plain IPv4/IPv6 unicast address: no scope id ('%eth0'), not 0.0.0.0 / :: / multicast."""
    try:
        ip = ipaddress.ip_address(value)
    except ValueError:
        return f"{value!r} is not an IP address"
    if "%" in value:
        return f"{value!r}: give the address without a '%scope' suffix"
    if ip.is_unspecified:
        return f"{value!r} is the any-address: name the address of the fleet's network interface"
    if ip.is_multicast:
        return f"{value!r} is a multicast address"
    if str(ip) != value and value.lower() != str(ip):
        return f"{value!r}: write the address in its plain form ({ip})"
    return None


# --- writing ---------------------------------------------------------------------------------


class UnsafeValue(ValueError):
    """A value a renderer refused to write (only reachable by bypassing ``deploy check``)."""


def _no_controls(value: str, where: str) -> None:
    bad = control_chars(value)
    if bad:
        raise UnsafeValue(f"{where}: refusing to write control characters {', '.join(bad)}")


def env_value(value: str, where: str = "value") -> str:
    """``value`` for a systemd EnvironmentFile line (also valid as a POSIX-shell word).

    Plain values go bare (so simple readers see them as is); anything else is double-quoted
    with '\\', '"', '$' and '`' escaped, which systemd and sh both read back as one value.
    """
    _no_controls(value, where)
    if _BARE.match(value):
        return value
    return '"' + re.sub(r'([\\"$`])', r"\\\1", value) + '"'


def unit_value(value: str, where: str = "value") -> str:
    """``value`` for a systemd unit setting: one line, '%' specifiers escaped."""
    _no_controls(value, where)
    return value.replace("%", "%%")


def unit_arg(value: str, where: str = "value") -> str:
    """One ExecStart argument: quoted by systemd's rules when it is not a bare word."""
    _no_controls(value, where)
    value = value.replace("%", "%%")
    if _BARE.match(value) and value:
        return value
    return '"' + re.sub(r'([\\"])', r"\\\1", value).replace("$", "$$") + '"'


def router_value(value: str, where: str = "value") -> str:
    """A mavlink-router ``key = value``: the format has no quoting, so only bare values pass."""
    _no_controls(value, where)
    if not _BARE.match(value) or "=" in value:
        raise UnsafeValue(f"{where}: {value!r} cannot be written into a mavlink-router config")
    return value
