"""A simulated galvo that answers the labkit galvo protocol on a real pseudo-terminal.

:class:`SimulatedGalvo` opens a pty pair (``os.openpty``), serves the protocol from a
background thread on the master side and exposes the slave's path as :attr:`SimulatedGalvo.port`,
so :class:`~labkit.capture.GalvoController` (or any serial terminal) talks to it exactly as to
hardware. ``mode="socket"`` serves the same protocol on ``socket://127.0.0.1:<port>``
instead. Latency and faults (dropped, garbled or truncated replies, error replies, a vanished
port) can be injected to exercise every error path.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time
import tty
from collections import deque
from dataclasses import dataclass, field

from labkit.capture.galvo import ERROR_CODES, MAX_LINE, frame_line, parse_line

__all__ = ["SimulatedGalvo", "GalvoDeviceModel", "FAULTS"]

#: Faults that :meth:`SimulatedGalvo.inject` understands.
FAULTS = ("drop", "garble", "truncate", "error", "disconnect")


@dataclass
class GalvoDeviceModel:
    r"""The device's logic, without any transport: one command line in, one reply out.

    A 12-bit DAC over ``v_range`` quantises the set voltage, as the reference firmware does.

    Examples
    --------
    >>> dev = GalvoDeviceModel()
    >>> dev.handle(b"V 1.0\n")
    b'OK V 0.9988*4C\n'
    >>> dev.handle(b"V 11\n")
    b'ERR 3 out of range -10.0000..10.0000*63\n'
    """

    v_range: tuple[float, float] = (-10.0, 10.0)
    dac_bits: int = 12
    model: str = "SIM-1"
    serial: str = "0001"
    firmware: str = "1.0"
    voltage: float = 0.0
    history: list[tuple[float, float]] = field(default_factory=list)

    def quantise(self, v: float) -> float:
        """Return the voltage the DAC really outputs for a request ``v``."""
        lo, hi = self.v_range
        steps = (1 << self.dac_bits) - 1
        code = round((v - lo) / (hi - lo) * steps)
        return lo + code * (hi - lo) / steps

    def _reply(self, payload: str) -> bytes:
        return frame_line(payload)

    def _err(self, code: int, text: str | None = None) -> bytes:
        return self._reply(f"ERR {code} {text or ERROR_CODES[code]}")

    def handle(self, raw: bytes) -> bytes:
        """Answer one received line (with or without its terminator)."""
        try:
            payload = parse_line(raw, require_checksum=False)
        except ValueError as exc:
            code = 4 if "checksum" in str(exc) else 5 if "longer" in str(exc) else 2
            return self._err(code)
        parts = payload.strip().split()
        if not parts:
            return self._err(1, "empty line")
        cmd, args = parts[0].upper(), parts[1:]
        if cmd == "*IDN?" and not args:
            return self._reply(f"OK *IDN? labkit-galvo,{self.model},{self.serial},{self.firmware}")
        if cmd == "RANGE?" and not args:
            lo, hi = self.v_range
            return self._reply(f"OK RANGE? {lo:.4f} {hi:.4f}")
        if cmd == "V?" and not args:
            return self._reply(f"OK V? {self.voltage:.4f}")
        if cmd == "V":
            if len(args) != 1:
                return self._err(2, "usage: V <volts>")
            try:
                v = float(args[0])
            except ValueError:
                return self._err(2, f"not a number: {args[0][:16]}")
            lo, hi = self.v_range
            if not lo <= v <= hi:  # also rejects nan
                return self._err(3, f"out of range {lo:.4f}..{hi:.4f}")
            self.voltage = self.quantise(v)
            self.history.append((time.monotonic(), self.voltage))
            return self._reply(f"OK V {self.voltage:.4f}")
        return self._err(1, f"unknown command {cmd[:16]}")


class SimulatedGalvo:
    r"""A galvo on a real pty (or TCP socket) answering the protocol from a thread.

    Parameters
    ----------
    latency_s : float, optional
        Delay before each reply (settable later through :attr:`latency_s`).
    mode : {"pty", "socket"}, optional
        Serve on a pseudo-terminal (:attr:`port` is its path, e.g. ``/dev/pts/5``) or on
        ``socket://127.0.0.1:<port>``.
    v_range : (float, float), optional
        The device's voltage range.

    Attributes
    ----------
    port : str
        What to hand to :class:`~labkit.capture.GalvoController`.
    device : GalvoDeviceModel
        The device state (current :attr:`voltage`, set-voltage history).
    received : list of bytes
        Every line received, in order (what the host really sent).

    Examples
    --------
    >>> import serial
    >>> with SimulatedGalvo() as sim:
    ...     ser = serial.serial_for_url(sim.port, timeout=1)
    ...     _ = ser.write(b"V?\n")
    ...     print(ser.readline())
    ...     ser.close()
    b'OK V? 0.0000*73\n'
    """

    def __init__(
        self,
        *,
        latency_s: float = 0.0,
        mode: str = "pty",
        v_range: tuple[float, float] = (-10.0, 10.0),
    ) -> None:
        if mode not in ("pty", "socket"):
            raise ValueError(f"expected `mode` 'pty' or 'socket', got {mode!r}")
        self.mode = mode
        self.latency_s = float(latency_s)
        self.device = GalvoDeviceModel(v_range=(float(v_range[0]), float(v_range[1])))
        self.received: list[bytes] = []
        self._faults: deque[str] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._disconnected = threading.Event()
        self._thread: threading.Thread | None = None
        self._master: int | None = None
        self._slave: int | None = None
        self._server: socket.socket | None = None
        self._conn: socket.socket | None = None
        self.port = ""
        self.start()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        """Open the transport and start serving (called by the constructor)."""
        if self._thread is not None:
            return
        if self.mode == "pty":
            self._master, self._slave = os.openpty()
            tty.setraw(self._slave)
            self.port = os.ttyname(self._slave)
            target = self._serve_pty
        else:
            self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._server.bind(("127.0.0.1", 0))
            self._server.listen(1)
            self.port = f"socket://127.0.0.1:{self._server.getsockname()[1]}"
            target = self._serve_socket
        self._thread = threading.Thread(target=target, name="SimulatedGalvo", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread and close everything (safe to call twice)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self._close_transport()
        if self._slave is not None:
            os.close(self._slave)
            self._slave = None
        if self._server is not None:
            self._server.close()
            self._server = None

    def __enter__(self) -> SimulatedGalvo:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"SimulatedGalvo(port={self.port!r}, voltage={self.voltage:.4f})"

    # -- state and faults ----------------------------------------------------------------
    @property
    def voltage(self) -> float:
        """The voltage the simulated DAC outputs now."""
        return self.device.voltage

    def inject(self, fault: str, count: int = 1) -> None:
        """Make the next ``count`` replies misbehave.

        ``"drop"`` sends nothing, ``"garble"`` flips a byte (checksum breaks),
        ``"truncate"`` sends half a line without its terminator, ``"error"`` answers
        ``ERR 6 device fault`` and ``"disconnect"`` closes the port as if the cable were
        pulled (the device stays gone).
        """
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; expected one of {FAULTS}")
        if not isinstance(count, int) or count < 1:
            raise ValueError(f"expected `count` >= 1, got {count!r}")
        with self._lock:
            self._faults.extend([fault] * count)

    def disconnect(self) -> None:
        """Vanish now, as if the USB cable were pulled."""
        self._disconnected.set()
        self._close_transport()

    # -- serving -------------------------------------------------------------------------
    def _close_transport(self) -> None:
        if self._master is not None:
            fd, self._master = self._master, None
            try:
                os.close(fd)
            except OSError:
                pass
        if self._conn is not None:
            conn, self._conn = self._conn, None
            try:
                conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            conn.close()

    def _respond(self, line: bytes) -> bytes | None:
        """Return the bytes to send for one received line (None: send nothing)."""
        self.received.append(line)
        reply = self.device.handle(line)
        with self._lock:
            fault = self._faults.popleft() if self._faults else None
        if self.latency_s > 0:
            time.sleep(self.latency_s)
        if fault == "disconnect":
            self.disconnect()
            return None
        if fault == "drop":
            return b""
        if fault == "garble":
            i = min(3, len(reply) - 2)
            return reply[:i] + bytes([reply[i] ^ 0x20]) + reply[i + 1 :]
        if fault == "truncate":
            return reply[: len(reply) // 2]
        if fault == "error":
            return frame_line(f"ERR 6 {ERROR_CODES[6]}")
        return reply

    def _lines(self, buf: bytearray, data: bytes) -> list[bytes]:
        buf.extend(data)
        out = []
        while True:
            i = buf.find(b"\n")
            if i < 0:
                if len(buf) > 4 * MAX_LINE:  # runaway input without newline: drop it
                    del buf[:]
                    out.append(b"x" * (MAX_LINE + 1))
                break
            out.append(bytes(buf[: i + 1]))
            del buf[: i + 1]
        return out

    def _serve_pty(self) -> None:
        buf = bytearray()
        while not self._stop.is_set() and not self._disconnected.is_set():
            fd = self._master
            if fd is None:
                break
            try:
                ready, _, _ = select.select([fd], [], [], 0.05)
                if not ready:
                    continue
                data = os.read(fd, 1024)
            except OSError:  # EIO while no client holds the slave open, or closed by us
                if self._master is None:
                    break
                time.sleep(0.01)
                continue
            for line in self._lines(buf, data):
                reply = self._respond(line)
                if reply and self._master is not None:
                    try:
                        os.write(self._master, reply)
                    except OSError:
                        pass

    def _serve_socket(self) -> None:
        server = self._server
        if server is None:
            return
        server.settimeout(0.05)
        while not self._stop.is_set() and not self._disconnected.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            except OSError:
                break
            conn.settimeout(0.05)
            self._conn = conn
            buf = bytearray()
            while not self._stop.is_set() and self._conn is conn:
                try:
                    data = conn.recv(1024)
                except TimeoutError:
                    continue
                except OSError:
                    break
                if not data:  # client closed: wait for the next one
                    break
                for line in self._lines(buf, data):
                    reply = self._respond(line)
                    if reply and self._conn is conn:
                        try:
                            conn.sendall(reply)
                        except OSError:
                            break
            if self._conn is conn:
                self._conn = None
                conn.close()
