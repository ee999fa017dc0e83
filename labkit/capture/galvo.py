r"""A serial driver for a one-mirror galvanometer scanner (the labkit galvo line protocol).

The protocol is documented in ``docs/galvo-protocol.md``. In short, every message is one
ASCII line ending in ``\n``; the host sends a command, optionally followed by ``*HH`` (an
XOR checksum in hex), and the device answers exactly one line::

    host:   V 2.5000*6F
    device: OK V 2.4982*49          (the voltage actually applied by the 12-bit DAC)
    host:   V 12*75
    device: ERR 3 out of range -10.0000..10.0000*63

Replies always carry the checksum and echo the command's keyword, so a corrupted reply or a
late reply to an earlier command can never be mistaken for the answer. The controller talks
through :func:`serial.serial_for_url`, so device paths (``/dev/ttyACM0``, ``COM3``),
pseudo-terminals and ``socket://host:port`` URLs all work.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from typing import Any

import serial

try:  # pyserial's POSIX backend lets termios.error (not an OSError) escape on a vanished tty
    import termios

    _PORT_ERRORS: tuple[type[Exception], ...] = (serial.SerialException, OSError, termios.error)
except ImportError:  # pragma: no cover - Windows
    _PORT_ERRORS = (serial.SerialException, OSError)

__all__ = [
    "GalvoController",
    "GalvoError",
    "GalvoIdentity",
    "ERROR_CODES",
    "checksum",
    "frame_line",
    "parse_line",
]

#: Error codes of the device's ``ERR <code> <text>`` replies.
ERROR_CODES: dict[int, str] = {
    1: "unknown command",
    2: "bad argument",
    3: "out of range",
    4: "checksum mismatch",
    5: "line too long",
    6: "device fault",
}

#: The longest line (without the terminator) either side may send.
MAX_LINE = 64

_LINE_RE = re.compile(r"^(?P<payload>[\x20-\x7e]*?)(?:\*(?P<cs>[0-9A-Fa-f]{2}))?$")


class GalvoError(RuntimeError):
    """A galvo command failed; the message says what happened and what to check.

    Attributes
    ----------
    kind : str
        One of ``"open"``, ``"timeout"``, ``"garbled"``, ``"device"`` (an ``ERR`` reply),
        ``"disconnected"``, ``"range"`` (refused before sending) or ``"closed"``.
    code : int or None
        The device's error code for ``kind == "device"``.
    """

    def __init__(self, message: str, *, kind: str, code: int | None = None) -> None:
        super().__init__(message)
        self.kind = kind
        self.code = code


class GalvoRangeError(GalvoError, ValueError):
    """A voltage outside the device's range; nothing was sent."""


@dataclass(frozen=True)
class GalvoIdentity:
    """What ``*IDN?`` reports: ``labkit-galvo,<model>,<serial>,<firmware>``."""

    vendor: str
    model: str
    serial: str
    firmware: str

    def as_dict(self) -> dict[str, str]:
        """Plain dict for a capture manifest."""
        return {
            "vendor": self.vendor,
            "model": self.model,
            "serial": self.serial,
            "firmware": self.firmware,
        }


def checksum(payload: str) -> str:
    """Return the XOR of the payload's bytes as two upper-case hex digits (NMEA style).

    Examples
    --------
    >>> checksum("V?")
    '69'
    """
    c = 0
    for b in payload.encode("ascii"):
        c ^= b
    return f"{c:02X}"


def frame_line(payload: str) -> bytes:
    r"""Return ``payload*HH\n`` as bytes.

    Examples
    --------
    >>> frame_line("V 1.0000")
    b'V 1.0000*69\n'
    """
    return f"{payload}*{checksum(payload)}\n".encode("ascii")


def parse_line(raw: bytes, *, require_checksum: bool) -> str:
    r"""Check one received line (terminator included or not) and return its payload.

    Raises
    ------
    ValueError
        If the line is not printable ASCII, too long, lacks a required checksum or the
        checksum does not match.

    Examples
    --------
    >>> parse_line(b"OK V? 1.0000*72\n", require_checksum=True)
    'OK V? 1.0000'
    """
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        raise ValueError(f"non-ASCII bytes in {raw!r}") from None
    text = text.rstrip("\n").rstrip("\r")
    if len(text) > MAX_LINE:
        raise ValueError(f"line longer than {MAX_LINE} characters: {text[:20]!r}...")
    m = _LINE_RE.match(text)
    if m is None:
        raise ValueError(f"unprintable characters in {raw!r}")
    payload, cs = m.group("payload"), m.group("cs")
    if cs is None:
        if require_checksum:
            raise ValueError(f"no checksum in {raw!r}")
    elif cs.upper() != checksum(payload):
        raise ValueError(f"checksum mismatch in {raw!r} (expected {checksum(payload)})")
    return payload


class GalvoController:
    """Drive a galvo scanner over a serial line (device path, pty or ``socket://`` URL).

    Parameters
    ----------
    port : str
        Anything :func:`serial.serial_for_url` accepts: ``/dev/ttyACM0``, ``COM3``, a pty
        path, ``socket://127.0.0.1:7000``.
    baudrate : int, optional
        Line speed; the reference firmware uses 115200 8N1.
    timeout_s : float, optional
        How long to wait for each reply. A command is attempted at most ``1 + retries``
        times, so a dead device is reported after about ``(1 + retries) * timeout_s``.
    retries : int, optional
        Extra attempts after a timeout, a garbled reply or a checksum error reported by
        the device. Commands are idempotent, so repeating one is safe.
    boot_s : float, optional
        Time to wait after opening before the first command (an Arduino Uno resets when
        the port opens and needs about 2 s); input received meanwhile is discarded.
    v_range : (float, float), optional
        Allowed voltage range. By default it is asked from the device (``RANGE?``) on
        first use.

    Examples
    --------
    >>> from labkit.capture import SimulatedGalvo
    >>> with SimulatedGalvo() as sim, GalvoController(sim.port, timeout_s=0.5) as galvo:
    ...     print(galvo.get_range(), round(galvo.set_voltage(2.5), 2))
    (-10.0, 10.0) 2.5
    """

    def __init__(
        self,
        port: str,
        *,
        baudrate: int = 115200,
        timeout_s: float = 1.0,
        retries: int = 2,
        boot_s: float = 0.0,
        v_range: tuple[float, float] | None = None,
    ) -> None:
        if not isinstance(port, str) or not port:
            raise TypeError(f"expected `port` as a device path or URL string, got {port!r}")
        if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"expected `timeout_s` > 0 seconds, got {timeout_s!r}")
        if not isinstance(retries, int) or isinstance(retries, bool) or not 0 <= retries <= 10:
            raise ValueError(f"expected `retries` as an int in 0..10, got {retries!r}")
        self.port = port
        self.timeout_s = float(timeout_s)
        self.retries = retries
        self._range: tuple[float, float] | None = None
        if v_range is not None:
            lo, hi = (float(v) for v in v_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(
                    f"expected `v_range` as (low, high) with low < high, got {v_range!r}"
                )
            self._range = (lo, hi)
        self.stats = {"commands": 0, "retries": 0}
        try:
            self._ser: Any = serial.serial_for_url(
                port, baudrate=baudrate, timeout=self.timeout_s, write_timeout=self.timeout_s
            )
        except _PORT_ERRORS + (ValueError,) as exc:
            raise GalvoError(
                f"cannot open galvo port {port!r}: {exc}. Check the cable, the port name "
                "(`labkit doctor` lists serial ports) and that no other program holds it",
                kind="open",
            ) from exc
        if boot_s > 0:
            time.sleep(boot_s)
        self._discard_input()

    # -- context manager -----------------------------------------------------------------
    def __enter__(self) -> GalvoController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._ser is None else "open"
        return f"GalvoController(port={self.port!r}, {state})"

    def close(self) -> None:
        """Close the port (safe to call twice)."""
        ser, self._ser = self._ser, None
        if ser is not None:
            # pyserial's socket:// close() skips socket.close() when shutdown() fails on an
            # already-dropped connection; close the socket ourselves so it never leaks.
            sock = getattr(ser, "_socket", None)
            try:
                ser.close()
            except _PORT_ERRORS:
                pass
            if sock is not None:
                sock.close()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` was called."""
        return self._ser is None

    # -- commands ------------------------------------------------------------------------
    def identify(self) -> GalvoIdentity:
        """Ask ``*IDN?``; return vendor, model, serial number and firmware version."""
        data = self._command("*IDN?")
        parts = data.split(",")
        if len(parts) != 4:
            raise GalvoError(
                f"unexpected identity {data!r} from {self.port}: expected "
                "'vendor,model,serial,firmware'. Is this a labkit galvo?",
                kind="garbled",
            )
        return GalvoIdentity(*parts)

    def get_range(self) -> tuple[float, float]:
        """Return the device's ``(low, high)`` voltage range (asked once, then cached)."""
        if self._range is None:
            data = self._command("RANGE?")
            try:
                lo, hi = (float(v) for v in data.split())
            except ValueError:
                raise GalvoError(
                    f"unexpected range {data!r} from {self.port}", kind="garbled"
                ) from None
            self._range = (lo, hi)
        return self._range

    def set_voltage(self, volts: float) -> float:
        """Set the control voltage; return the voltage actually applied (DAC-quantised).

        Raises
        ------
        GalvoRangeError
            If ``volts`` is outside :meth:`get_range` (nothing is sent).
        GalvoError
            On a timeout, garbled replies, an error reply or a vanished port.
        """
        if (
            isinstance(volts, bool)
            or not isinstance(volts, (int, float))
            and not hasattr(volts, "__float__")
        ):
            raise TypeError(f"expected `volts` as a real number, got {type(volts).__name__}")
        v = float(volts)
        lo, hi = self.get_range()
        if not math.isfinite(v) or not lo <= v <= hi:
            raise GalvoRangeError(
                f"refusing to send {v!r} V: outside the galvo's range {lo:g}..{hi:g} V "
                "(nothing was sent)",
                kind="range",
            )
        data = self._command(f"V {v:.4f}")
        return self._parse_float(data, "V")

    def get_voltage(self) -> float:
        """Return the voltage the device is applying now."""
        return self._parse_float(self._command("V?"), "V?")

    # -- plumbing ------------------------------------------------------------------------
    def _parse_float(self, data: str, cmd: str) -> float:
        try:
            return float(data)
        except ValueError:
            raise GalvoError(
                f"unexpected reply data {data!r} to {cmd!r} from {self.port}", kind="garbled"
            ) from None

    def _discard_input(self) -> None:
        try:
            self._ser.reset_input_buffer()
        except _PORT_ERRORS as exc:
            raise self._vanished(exc) from exc

    def _vanished(self, exc: BaseException) -> GalvoError:
        self.close()
        return GalvoError(
            f"the galvo port {self.port} vanished ({exc}); was the device unplugged or "
            "reset? Reconnect it and open a new GalvoController",
            kind="disconnected",
        )

    def _command(self, cmd: str) -> str:
        """Send ``cmd``; return the reply's data after ``OK <keyword>``."""
        if self._ser is None:
            raise GalvoError(f"the galvo on {self.port} is closed", kind="closed")
        keyword = cmd.split()[0]
        attempts = 1 + self.retries
        problems: list[str] = []
        self.stats["commands"] += 1
        for attempt in range(attempts):
            if attempt:
                self.stats["retries"] += 1
            self._discard_input()
            try:
                self._ser.write(frame_line(cmd))
                self._ser.flush()
                raw = self._ser.read_until(b"\n", MAX_LINE + 8)
            except _PORT_ERRORS as exc:
                raise self._vanished(exc) from exc
            if not raw:
                problems.append(f"no reply within {self.timeout_s:g} s")
                continue
            if not raw.endswith(b"\n"):
                problems.append(f"incomplete reply {raw!r}")
                continue
            try:
                payload = parse_line(raw, require_checksum=True)
            except ValueError as exc:
                problems.append(f"garbled reply ({exc})")
                continue
            parts = payload.split(" ", 2)
            if parts[0] == "ERR":
                try:
                    code = int(parts[1])
                except (IndexError, ValueError):
                    problems.append(f"malformed error reply {payload!r}")
                    continue
                text = parts[2] if len(parts) > 2 else ERROR_CODES.get(code, "")
                if code == 4:  # our line was corrupted on the way: sending again is safe
                    problems.append(f"device reported a checksum mismatch ({text})")
                    continue
                raise GalvoError(
                    f"the galvo refused {cmd!r}: error {code} ({text})", kind="device", code=code
                )
            if parts[0] != "OK" or len(parts) < 2 or parts[1] != keyword:
                problems.append(f"reply {payload!r} does not answer {keyword!r}")
                continue
            return parts[2] if len(parts) > 2 else ""
        timeouts = all(p.startswith("no reply") for p in problems)
        advice = (
            "check the cable, the port, the baud rate and that the device is powered"
            if timeouts
            else "check the baud rate, the cable and electrical noise"
        )
        raise GalvoError(
            f"galvo on {self.port} failed {cmd!r} after {attempts} attempt(s): "
            + "; ".join(problems)
            + f". {advice}",
            kind="timeout" if timeouts else "garbled",
        )
