"""The vehicle's MAVLink links: any pymavlink connection string, MAVLink 2, optionally signed.

On UDP every datagram carries whole frames, so a frame cut off at the end of a datagram is junk:
it is dropped with the datagram instead of swallowing the start of the next one (a stream link,
TCP or serial, keeps pymavlink's byte-stream parsing).

Sending, the packets of one outer frame are queued and leave together (`flush`, which the endpoint
calls after answering and after each frame's telemetry): on UDP several whole frames in one
datagram of at most MAX_DATAGRAM bytes, as ArduPilot's own UDP links send them and every MAVLink
parser (pymavlink, MAVSDK, QGroundControl) reads them; one system call instead of one per packet
was a quarter of the SITL's time.

pymavlink picks its wire protocol from the MAVLINK20 environment variable when a connection is
made, so it is set here before the first one: the vehicle speaks MAVLink 2 only.
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402  (after MAVLINK20, which pymavlink reads)
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from flightstack.mavlink import codec  # noqa: E402
from flightstack.mavlink.signing import allow_unsigned, make_checker  # noqa: E402

SYSTEM_ID = 1
COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1: MAVSDK and QGC only talk to an autopilot on 1
MAX_DATAGRAM = 1472  # bytes: an Ethernet MTU (1500) less the IPv4 and UDP headers, so no datagram fragments


class Link:
    def __init__(self, url: str, link_id: int) -> None:
        self.url = url
        self.link_id = link_id
        try:
            self.conn = mavutil.mavlink_connection(
                url, source_system=SYSTEM_ID, source_component=COMPONENT_ID, dialect="ardupilotmega"
            )
        except Exception as e:  # pymavlink raises bare exceptions for bad URLs and busy ports
            raise ValueError(f"--mavlink {url}: cannot open ({e})") from None
        self.conn.mav.robust_parsing = True
        self._datagrams = isinstance(self.conn, mavutil.mavudp)
        self._out: list[bytes] = []  # packed, not yet sent: the datagram being filled
        self._out_bytes = 0
        self._full: list[bytes] = []  # whole datagrams waiting for `flush`

    def enable_signing(self, key: bytes, stream_timestamps: dict) -> None:
        self.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=allow_unsigned, link_id=self.link_id)
        # bind our replay-safe check in place of pymavlink's (see signing.py)
        self.conn.mav.check_signature = make_checker(stream_timestamps).__get__(self.conn.mav)

    def receive(self) -> list:
        """Every message waiting on this link (parsed; bad data dropped)."""
        if self._datagrams:
            return self._receive_datagrams()
        out = []
        while True:
            try:
                msg = self.conn.recv_msg()
            except (OSError, ValueError):  # a peer went away, or a datagram pymavlink cannot frame
                break
            if msg is None:
                break
            if msg.get_type() != "BAD_DATA":
                out.append(msg)
        return out

    def _receive_datagrams(self) -> list:
        out = []
        parser = self.conn.mav
        while True:
            try:
                data = self.conn.recv()
            except OSError:
                break
            if not data:
                break
            out.extend(m for m in parser.parse_buffer(data) or () if m.get_type() != "BAD_DATA")
            parser.buf, parser.buf_index = bytearray(), 0  # drop a frame cut off by the datagram's end
            parser.expected_length = mav.HEADER_LEN_V1 + 2
        return out

    def send(self, msg) -> bytes:
        """Pack and queue for the next `flush`; returns the packet as sent (for the tlog)."""
        return self._queue(codec.pack(msg, self.conn.mav))

    def send_values(self, kind, values) -> bytes:
        """`send` of the hot message of class `kind` with these payload values in wire order
        (codec.FIELDS), packed without a message object unless the link signs."""
        m = self.conn.mav
        return self._queue(codec.message(kind, values).pack(m) if m.signing.sign_outgoing else codec.pack_values(kind, values, m))

    def _queue(self, buf: bytes) -> bytes:
        self.conn.mav.seq = (self.conn.mav.seq + 1) % 256
        if self._out_bytes + len(buf) > MAX_DATAGRAM:
            self._full.append(b"".join(self._out))
            self._out.clear()
            self._out_bytes = 0
        self._out.append(buf)
        self._out_bytes += len(buf)
        return buf

    def flush(self) -> None:
        """Send what is queued: one write per datagram of whole packets (on a stream link, of at
        most MAX_DATAGRAM bytes too)."""
        if self._out:
            self._full.append(b"".join(self._out))
            self._out.clear()
            self._out_bytes = 0
        for data in self._full:
            try:
                self.conn.write(data)
            except OSError:
                pass  # nobody listening on a udpout/tcp peer yet: telemetry is fire-and-forget
        self._full.clear()

    def close(self) -> None:
        self.flush()
        self.conn.close()
