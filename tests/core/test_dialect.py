"""The project dialect: generated from events.xml, not stale, and wire-compatible with PX4."""

from __future__ import annotations

import pytest

from companion.dialect import mavlink, px4_events
from companion.dialect.generate import OUTPUT, generate_text


def test_committed_dialect_is_what_mavgen_writes_from_events_xml():
    assert OUTPUT.read_text() == generate_text(), "run python -m companion.dialect.generate"


@pytest.mark.parametrize(
    ("name", "msgid", "crc_extra"),
    [
        # CRC_EXTRA of the MAVLink common definitions (what PX4 is built with): a field order or
        # type mistake in events.xml changes it and PX4's frames would fail the CRC.
        ("EVENT", 410, 160),
        ("CURRENT_EVENT_SEQUENCE", 411, 106),
        ("REQUEST_EVENT", 412, 33),
        ("RESPONSE_EVENT_ERROR", 413, 77),
        ("HEARTBEAT", 0, 50),
        ("STATUSTEXT", 253, 83),
    ],
)
def test_message_ids_and_crc_extra_match_the_mavlink_definitions(name, msgid, crc_extra):
    cls = getattr(mavlink, f"MAVLink_{name.lower()}_message")
    assert (cls.id, cls.crc_extra) == (msgid, crc_extra)


def test_event_round_trips_through_the_codec_and_the_shared_table():
    spec = px4_events.BY_NAME["navigator_takeoff_default_alt"]
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = sender.event_encode(0, 0, spec.id, 1234, 7, 0x66, px4_events.pack_arguments(spec, 2.5))
    decoded = mavlink.MAVLink(None).decode(bytearray(frame.pack(sender)))
    assert decoded.get_type() == "EVENT" and decoded.sequence == 7
    event = px4_events.decode(decoded.id, decoded.arguments, decoded.log_levels)
    assert event.known and event.text == "Using default takeoff altitude: 2.50 m"
    assert event.level == "info"


def test_unknown_event_keeps_its_id_and_raw_arguments():
    event = px4_events.decode(0xABCDEF, bytes([1, 2, 3]) + bytes(37), 0x33)
    assert not event.known
    assert "0xabcdef" in event.text and "010203" in event.text
    assert event.level == "error"


def test_reason_placeholders_use_pilot_words():
    spec = px4_events.BY_NAME["commander_disarmed_by"]
    assert px4_events.decode(spec.id, px4_events.pack_arguments(spec, 6)).text == (
        "Disarmed by landing"
    )
