"""The parameter protocol of the mock vehicle: PARAM_REQUEST_LIST / _READ / PARAM_SET.

``ParamProtocol`` answers from the vehicle's ``ParamStore`` (``params.py`` owns the values
and their wire encoding); a changed value is echoed on every link, as PX4 does, and
reported to ``on_change`` so the parts that cache a parameter can follow.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .link import VehicleLink
from .messages import S_PARAM_VALUE, param_value_payload
from .params import HASH_CHECK_INDEX, HASH_CHECK_NAME, MAV_PARAM_TYPE_UINT32, ParamStore


class ParamProtocol:
    """PX4's parameter microservice for one vehicle (own sysid, compid or 0)."""

    def __init__(
        self,
        params: ParamStore,
        links: Mapping[str, VehicleLink],
        sysid: int,
        compid: int,
        on_change: Callable[[str], None],
    ) -> None:
        self.params = params
        self.links = links
        self.sysid = sysid
        self.compid = compid
        self.on_change = on_change

    def _addressed(self, msg: Any) -> bool:
        return bool(msg.target_system == self.sysid and msg.target_component in (self.compid, 0))

    def _value_payload(self, name: str) -> bytes | None:
        p = self.params.param(name)
        if p is None:
            return None
        return param_value_payload(
            name, p.value, p.ptype, len(self.params), self.params.index_of(name)
        )

    def _hash_payload(self) -> bytes:
        return param_value_payload(
            HASH_CHECK_NAME,
            self.params.hash(),
            MAV_PARAM_TYPE_UINT32,
            len(self.params),
            HASH_CHECK_INDEX,
        )

    def on_request_list(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        link.send_payload(S_PARAM_VALUE, self._hash_payload())
        for name in self.params.names():
            payload = self._value_payload(name)
            assert payload is not None
            link.send_payload(S_PARAM_VALUE, payload)

    def on_request_read(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        if msg.param_index == -1 or msg.param_index >= 65535:
            name = msg.param_id
            if name == HASH_CHECK_NAME:
                link.send_payload(S_PARAM_VALUE, self._hash_payload())
                return
        else:
            p = self.params.by_index(msg.param_index)
            if p is None:
                return
            name = p.name
        payload = self._value_payload(name)
        if payload is not None:
            link.send_payload(S_PARAM_VALUE, payload)

    def on_set(self, msg: Any, link: VehicleLink, now: float) -> None:
        if not self._addressed(msg):
            return
        buf = bytes(msg.get_msgbuf())
        hdr = 10 if buf[:1] == b"\xfd" else 6
        raw = (buf[hdr : hdr + 4] + bytes(4))[:4]
        p = self.params.set_from_wire(msg.param_id, msg.param_value, msg.param_type, raw)
        if p is None:
            return
        self.on_change(p.name)
        payload = self._value_payload(p.name)
        assert payload is not None
        for lk in self.links.values():  # PX4 broadcasts a changed value on every link
            lk.send_payload(S_PARAM_VALUE, payload)
