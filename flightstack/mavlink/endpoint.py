"""The vehicle's MAVLink endpoint: reads every link, dispatches each message, sends telemetry.

Identity: system 1, component 1, an ArduPilot copter. Every field from the wire is untrusted:
messages for another system or component, from ourselves, of unknown type or with bad values are
ignored or refused and change nothing; a handler that still fails on malformed input is counted
and reported, never allowed to stop the vehicle. Time stamps sent are simulated time (`t_us`).

The in-process mocap (the simulated Optitrack) uses `feed_mocap`: its sample takes the path of an
ATT_POS_MOCAP from a bridge (component MOCAP_COMPONENT) after parsing, rounded to the message's
float32 fields, without the packing and parsing (tests/mavlink/test_mocap_feed.py pins the two
paths to each other); with a tlog it is logged as the message too.
"""

from __future__ import annotations

import math
import sys
from typing import Callable, Iterable

from pymavlink.dialects.v20 import ardupilotmega as mav

from flightstack.commander.commander import CommandRefused, Commander
from flightstack.commander.modes import Mode, mode_from_number
from flightstack.health import mocap as mocap_gate
from flightstack.logging.tlog import TlogWriter
from flightstack.mavlink.commands import CommandHandler
from flightstack.mavlink.frames import global_to_ned
from flightstack.mavlink import codec
from flightstack.mavlink.links import COMPONENT_ID, SYSTEM_ID, Link
from flightstack.mavlink.missions import MissionProtocol
from flightstack.mavlink.mocap import MocapInput, as_att_pos_mocap
from flightstack.mavlink.params import ParamProtocol
from flightstack.mavlink.rc import RcInput
from flightstack.mavlink.streams import Streams
from flightstack.mavlink.telemetry import RotorTelemetry, TelemetryBuilder
from flightstack.params import ParamTable

MOCAP_COMPONENT = mav.MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY  # the in-process Optitrack's component id
_MOCAP_SENDER = (SYSTEM_ID, MOCAP_COMPONENT)
_HANDLER_FAULTS = (ValueError, TypeError, OverflowError, ArithmeticError, IndexError, KeyError)
FTP_NAK, FTP_ERR_UNKNOWN_COMMAND = 129, 7
_NO_COVARIANCE = (0.0,) * 21  # ATT_POS_MOCAP's covariance as a bridge without one sends it (pymavlink's default)
TEXT_REPEAT_US = 1_000_000  # the same STATUSTEXT at most once a second (streamed refusals)

# SET_POSITION_TARGET_* type_mask bits
_POS_IGNORE = 0b111
_VEL_IGNORE = 0b111000
_YAW_IGNORE = 1 << 10


def statustext_chunks(severity: int, text: str, text_id: int) -> list:
    """STATUSTEXT for any length: one message if it fits 50 bytes, else MAVLink 2 chunks (same id,
    chunk_seq 0, 1, ...; the last one shorter than 50 bytes, empty if need be), which QGroundControl
    and MAVSDK reassemble."""
    data = text.encode("utf-8")
    if len(data) <= 50:
        return [mav.MAVLink_statustext_message(severity, data)]
    parts = [data[i:i + 50] for i in range(0, len(data), 50)]
    if len(parts[-1]) == 50:
        parts.append(b"")
    return [mav.MAVLink_statustext_message(severity, p, text_id, k) for k, p in enumerate(parts)]


class Endpoint:
    def __init__(self, urls: Iterable[str], commander: Commander, fc, params: ParamTable,
                 rotors: Callable[[], RotorTelemetry], signing_key: bytes | None = None,
                 tlog: TlogWriter | None = None) -> None:
        self.links = [Link(u, i) for i, u in enumerate(urls)]
        if signing_key is not None:
            shared: dict = {}
            for link in self.links:
                link.enable_signing(signing_key, shared)
        self.cmd = commander
        self.fc = fc
        self.tlog = tlog
        self.t_us = 0
        # the newest of our own time stamps a ground station echoed (a TIMESYNC response with it as
        # ts1): what it has read up to, for a SITL's flow control (SIM_ACK_LEAD)
        self.acked_us = 0
        self.handler_errors = 0
        self.streams = Streams()
        self.rc = RcInput(commander)
        self.builder = TelemetryBuilder(fc, commander, rotors, self.rc)
        self.params = ParamProtocol(params, self.say)
        self.commands = CommandHandler(commander, self.streams, self.builder, self.say)
        self.missions = MissionProtocol(commander, self.say, lambda: self.t_us)
        self.mocap = MocapInput(params)
        self._internal_out = mav.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=MOCAP_COMPONENT)  # for the tlog
        self._log_mav = mav.MAVLink(None, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self._texts: list[tuple[int, str]] = []
        self._last_text: dict[str, int] = {}
        self._last_home = None
        self._last_item = None
        self._last_landed = None
        self._last_breaches = 0
        self._text_id = 0
        self.on_text: Callable[[int, int, str], None] | None = None  # each STATUSTEXT sent: (t_us, severity, text)
        self.before_send: Callable[[], None] | None = None  # flush's hook: the owner's own log written first
        self._handlers: dict[str, Callable] = {
            "HEARTBEAT": self._heartbeat,
            "PARAM_REQUEST_LIST": lambda m, r: self.params.request_list(r),
            "PARAM_REQUEST_READ": lambda m, r: self.params.request_read(m, r),
            "PARAM_SET": lambda m, r: self.params.set(m, r),
            "COMMAND_LONG": lambda m, r: self.commands.handle(m, r, self.t_us),
            "COMMAND_INT": lambda m, r: self.commands.handle(m, r, self.t_us),
            "SET_MODE": self._set_mode,
            "MISSION_REQUEST_LIST": lambda m, r: self.missions.request_list(m, r),
            "MISSION_REQUEST_INT": lambda m, r: self.missions.request_item(m, r, as_int=True),
            "MISSION_REQUEST": lambda m, r: self.missions.request_item(m, r, as_int=False),
            "MISSION_COUNT": lambda m, r: self.missions.count(m, r),
            "MISSION_ITEM_INT": lambda m, r: self.missions.item(m, r, is_int=True),
            "MISSION_ITEM": lambda m, r: self.missions.item(m, r, is_int=False),
            "MISSION_CLEAR_ALL": lambda m, r: self.missions.clear_all(m, r),
            "MISSION_SET_CURRENT": self._mission_set_current,
            "REQUEST_DATA_STREAM": self._request_data_stream,
            "TIMESYNC": self._timesync,
            "FILE_TRANSFER_PROTOCOL": self._ftp,
            "ATT_POS_MOCAP": self._mocap,
            "VISION_POSITION_ESTIMATE": self._mocap,
            "ODOMETRY": self._mocap,
            "SET_POSITION_TARGET_LOCAL_NED": self._position_target_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._position_target_global,
            "RC_CHANNELS_OVERRIDE": lambda m, r: self.rc.override(m, self.t_us),
        }

    # -- input -----------------------------------------------------------------------------------
    def poll(self, t_us: int) -> int:
        """Handle everything that arrived on every link; how many messages that was."""
        self.t_us = t_us
        n = 0
        for link in self.links:
            for msg in link.receive():
                self._log(msg.get_msgbuf())
                self.handle(msg, link)
                n += 1
        if n:
            self.flush()  # the answers leave now, not with the frame's telemetry
        return n

    def flush(self) -> None:
        """Send every link's queued packets (links.Link.flush), the logs written first (the tlog's
        packets, then `before_send`), so a log on disk is never behind what a link has sent."""
        if self.tlog is not None:
            self.tlog.flush()
        if self.before_send is not None:
            self.before_send()
        for link in self.links:
            link.flush()

    def feed_mocap(self, s) -> None:
        """An in-process mocap sample (MocapSample), handled as the ATT_POS_MOCAP a bridge would send."""
        if self.tlog is not None:
            self.log_mocap(s.t_us, s.position, s.q)
        try:
            self._take_mocap(self.mocap.take(_MOCAP_SENDER, *as_att_pos_mocap(s), self.t_us))
        except _HANDLER_FAULTS as e:
            self._handler_failed("ATT_POS_MOCAP", _MOCAP_SENDER, e)

    def log_mocap(self, t_us: int, position, q) -> None:
        """The tlog's ATT_POS_MOCAP of an in-process mocap sample (there is a tlog), as a bridge
        would have sent it: the packet `feed_mocap` logs, also for the SITL's compiled intake."""
        out = self._internal_out
        self._log(codec.pack_values(mav.MAVLink_att_pos_mocap_message, (t_us, *q, *position, *_NO_COVARIANCE), out))
        out.seq = (out.seq + 1) % 256

    def handle(self, msg, link: Link | None) -> None:
        if msg.get_srcSystem() == SYSTEM_ID and msg.get_srcComponent() == COMPONENT_ID:
            return  # our own packets, echoed back by a loop in the network
        handler = self._handlers.get(msg.get_type())
        if handler is None or not self._addressed_to_us(msg):
            return
        try:
            handler(msg, self._reply_to(link))
        except _HANDLER_FAULTS as e:
            self._handler_failed(msg.get_type(), (msg.get_srcSystem(), msg.get_srcComponent()), e)

    def _handler_failed(self, kind: str, sender: tuple[int, int], e: Exception) -> None:
        self.handler_errors += 1
        print(f"mavlink: {kind} from {sender[0]}/{sender[1]} ignored: {type(e).__name__}: {e}", file=sys.stderr)

    @staticmethod
    def _addressed_to_us(msg) -> bool:
        fields = msg.get_fieldnames()
        if "target_system" in fields and msg.target_system not in (0, SYSTEM_ID):
            return False
        if "target_component" in fields and msg.target_component not in (0, COMPONENT_ID):
            return False
        return True

    def _reply_to(self, link: Link | None) -> Callable:
        targets = [link] if link is not None else self.links
        return lambda m: self._send(m, targets)

    # -- output ----------------------------------------------------------------------------------
    def broadcast(self, msg) -> None:
        self._send(msg, self.links)

    def _send(self, msg, links: list[Link]) -> None:
        self._out(links, lambda link: link.send(msg), lambda: codec.pack(msg, self._log_mav))

    def _broadcast_values(self, kind, values) -> None:
        """`broadcast` of a hot message given as its payload (TelemetryBuilder.payloads)."""
        self._out(self.links, lambda link: link.send_values(kind, values),
                  lambda: codec.pack_values(kind, values, self._log_mav))

    def _out(self, links: list[Link], send: Callable, pack: Callable[[], bytes]) -> None:
        """`send` on each link, and the packet as the first link sent it to the tlog (`pack`ed
        for it alone without a link)."""
        buf = None
        for link in links:
            sent = send(link)
            buf = buf or sent
        if self.tlog is not None:
            self._log(buf if buf is not None else pack())

    def _log(self, buf: bytes) -> None:
        if self.tlog is not None:
            self.tlog.add(self.t_us, bytes(buf))

    def say(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT; the same text is sent at most once a second."""
        last = self._last_text.get(text)
        if last is not None and self.t_us - last < TEXT_REPEAT_US:
            return
        if len(self._last_text) > 256:  # forget texts not repeated lately (bounded memory)
            self._last_text = {k: t for k, t in self._last_text.items() if self.t_us - t < TEXT_REPEAT_US}
        self._last_text[text] = self.t_us
        self._texts.append((severity, text))

    @property
    def silent(self) -> bool:
        """Whether a frame's telemetry has nothing to send: no link or tlog reads it and no text waits
        (the commander's or queued here). sitl/quiet.py flies frames in one call only then."""
        return not self.links and self.tlog is None and not self.cmd.texts and not self._texts

    def _next_text_id(self) -> int:
        self._text_id = self._text_id % 65535 + 1  # 1..65535: 0 means "not chunked"
        return self._text_id

    def send_telemetry(self, t_us: int, flush: bool = True, state=None) -> None:
        """Events first (texts, mission progress, parameter changes), then the streams that are due;
        `flush` False leaves the packets queued on the links and the tlog for `flush`; `state`:
        the controller's state now, if the caller has it (else the builders read it)."""
        self.t_us = t_us
        for severity, text in self.cmd.texts:
            self.say(severity, text)
        self.cmd.texts.clear()
        for severity, text in self._texts:
            if self.on_text is not None:
                self.on_text(t_us, severity, text)
            for m in statustext_chunks(severity, text, self._next_text_id()):
                self.broadcast(m)
        self._texts.clear()
        if not self.links and self.tlog is None:  # the rest would reach no one (the texts reach on_text)
            self.cmd.reached.clear()
            self.params.pump(self.broadcast)
            return
        for seq in self.cmd.reached:
            self.broadcast(mav.MAVLink_mission_item_reached_message(seq))
        self.cmd.reached.clear()
        item = (self.cmd.current_item, self.cmd.mission_state(), len(self.cmd.mission))
        if item != self._last_item:  # a new current item, mission state or mission: at once
            self._last_item = item
            self.broadcast(self.builder.mission_current(t_us))
        landed = self.builder.landed_state()
        if landed != self._last_landed:  # at once, not at the next 1 Hz EXTENDED_SYS_STATE
            self._last_landed = landed
            self.broadcast(self.builder.extended_sys_state(t_us))
        if self.cmd.health.breach_count != self._last_breaches:  # a new fence breach: at once, as ArduPilot
            self._last_breaches = self.cmd.health.breach_count
            for m in self.builder.fence_status(t_us):
                self.broadcast(m)
        if self.cmd.home != self._last_home:
            self._last_home = self.cmd.home
            self.broadcast(self.builder.home_position(t_us))
        self.params.pump(self.broadcast)
        self.missions.pump()
        due = self.streams.due(t_us)
        if due:
            b = self.builder
            b.frame_state = state if state is not None else self.fc.state
            try:
                for name in due:
                    payloads = b.payloads(name, t_us)
                    if payloads is None:
                        for m in b.build(name, t_us):
                            self.broadcast(m)
                    else:
                        for kind, values in payloads:
                            self._broadcast_values(kind, values)
            finally:
                b.frame_state = None
        if flush:
            self.flush()

    def close(self) -> None:
        for link in self.links:
            link.close()
        if self.tlog is not None:
            self.tlog.close()

    # -- handlers --------------------------------------------------------------------------------
    def _heartbeat(self, msg, reply) -> None:
        if msg.type == mav.MAV_TYPE_GCS:
            self.cmd.on_gcs_heartbeat(self.t_us, msg.get_signed())

    def _set_mode(self, msg, reply) -> None:
        mode = mode_from_number(msg.custom_mode) if msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED else None
        result = mav.MAV_RESULT_DENIED
        if mode is None:
            self.say(4, f"set mode: {msg.custom_mode} is not an ArduCopter mode of this vehicle")
        else:
            try:
                self.cmd.set_mode(mode)
                result = mav.MAV_RESULT_ACCEPTED
            except CommandRefused as e:
                self.say(4, e.reason)
        # ArduPilot acknowledges SET_MODE with the message id as the command id
        reply(mav.MAVLink_command_ack_message(mav.MAVLINK_MSG_ID_SET_MODE, result, 0, 0,
                                              msg.get_srcSystem(), msg.get_srcComponent()))

    def _mission_set_current(self, msg, reply) -> None:
        """No ack exists for MISSION_SET_CURRENT: MISSION_CURRENT answers it (also when unchanged)."""
        try:
            self.cmd.set_current_item(msg.seq)
        except CommandRefused as e:
            self.say(4, e.reason)
        reply(self.builder.mission_current(self.t_us))

    def _request_data_stream(self, msg, reply) -> None:
        try:
            self.streams.set_group_rate(msg.req_stream_id, msg.req_message_rate, bool(msg.start_stop), self.t_us)
        except ValueError as e:  # a refused rate: said, not a handler fault (no ACK exists)
            self.say(4, f"data stream: {e}")

    def _timesync(self, msg, reply) -> None:
        if msg.tc1 == 0:  # a request: answer with our (simulated) time in ns
            reply(mav.MAVLink_timesync_message(self.t_us * 1000, msg.ts1))
        elif 0 <= msg.ts1 // 1000 <= self.t_us:  # a response echoing one of our time stamps: read up to there
            self.acked_us = max(self.acked_us, msg.ts1 // 1000)

    def _ftp(self, msg, reply) -> None:
        """No MAVLink FTP here: NAK every request so MAVProxy falls back to the parameter protocol."""
        p = bytes(msg.payload)
        seq = (int.from_bytes(p[0:2], "little") + 1) % 65536
        payload = list(seq.to_bytes(2, "little")) + [p[2], FTP_NAK, 1, p[3], 0, 0, 0, 0, 0, 0, FTP_ERR_UNKNOWN_COMMAND]
        reply(mav.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), payload + [0] * (251 - len(payload))
        ))

    def _mocap_verdict(self, sample, st) -> int:
        """The mocap gate (flightstack/health/mocap.py) against the estimate `st`, armed only (on the
        ground any frame may start a new fix), with room for the estimate's speed times the frame's age."""
        if not self.fc.armed or self.cmd.failsafes.last_mocap_us is None:
            return self.cmd.health.mocap_verdict(sample, None)
        slack = math.hypot(*st.velocity) * max(0.0, (self.t_us - sample.t_us) * 1e-6)
        return self.cmd.health.mocap_verdict(sample, st.position, slack)

    def _mocap(self, msg, reply) -> None:
        self._take_mocap(self.mocap.decode(msg, self.t_us))

    def _take_mocap(self, sample) -> None:
        """A sample that passed the input's checks (its age among them), through the gate to the
        estimator (fused, or restarted on it when the gate re-acquires) and the failsafe's clock
        (the newest fused frame's exposure)."""
        if sample is None:
            return
        st = self.fc.state  # the estimate before this sample: the gate's and the innovation's base
        verdict = self._mocap_verdict(sample, st)
        if verdict == mocap_gate.REACQUIRE:
            self.fc.restart_estimate(sample)
            self.say(4, f"Mocap re-acquired: estimate restarted {math.dist(sample.position, st.position):.2f} m "
                        f"away after {self.cmd.params['EST_MOC_RETRY']:g} s of rejected frames")
        elif verdict != mocap_gate.ACCEPT:
            return
        else:
            self.builder.innovation = tuple(m - e for m, e in zip(sample.position, st.position))
            self.fc.on_mocap(sample)
        self.cmd.on_mocap(sample.t_us)

    def _position_target_local(self, msg, reply) -> None:
        if msg.coordinate_frame not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED):
            self.say(4, f"set-point frame {msg.coordinate_frame} not supported (LOCAL_NED, LOCAL_OFFSET_NED)")
            return
        # an offset from the current target, not the estimate (ArduCopter's): "offset 0" repeated holds
        offset = self.cmd.goal if msg.coordinate_frame == mav.MAV_FRAME_LOCAL_OFFSET_NED else (0.0, 0.0, 0.0)
        self._guided(msg, lambda: (msg.x + offset[0], msg.y + offset[1], msg.z + offset[2]))

    def _position_target_global(self, msg, reply) -> None:
        if msg.coordinate_frame not in (mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
            self.say(4, f"set-point frame {msg.coordinate_frame} not supported (GLOBAL_INT, GLOBAL_RELATIVE_ALT_INT)")
            return

        def target():
            return global_to_ned(self.cmd, msg.coordinate_frame, msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt)

        self._guided(msg, target)

    def _guided(self, msg, target: Callable) -> None:
        """The set-point rules of flightstack/mavlink/fields.py (SETPOINT_RULES): a refused one keeps
        the target as it was."""
        yaw = None if msg.type_mask & _YAW_IGNORE else msg.yaw
        try:
            if self.cmd.mode is not Mode.GUIDED:
                raise CommandRefused("set-point needs GUIDED")
            if yaw is not None and not math.isfinite(yaw):
                raise CommandRefused("set-point: yaw not finite")
            if not msg.type_mask & _POS_IGNORE:  # as ArduCopter: any ignore bit ignores the vector
                self.cmd.goto(target(), yaw)
            elif not msg.type_mask & _VEL_IGNORE:
                self.cmd.fly_velocity((msg.vx, msg.vy, msg.vz), yaw)
            else:
                raise CommandRefused("set-point: neither position nor velocity (acceleration not supported)")
        except CommandRefused as e:
            self.say(4, e.reason)
