"""The galvo driver against the simulated galvo, through pyserial on a real pty / TCP socket."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest
import serial

from labkit.capture import GalvoController, GalvoError, SimulatedGalvo
from labkit.capture.galvo import GalvoRangeError, checksum, frame_line, parse_line
from labkit.capture.simulated_galvo import GalvoDeviceModel

FAST = 0.2  # reply timeout for the fault tests (s)


@pytest.fixture
def sim():
    with SimulatedGalvo() as s:
        yield s


@pytest.fixture
def galvo(sim):
    with GalvoController(sim.port, timeout_s=FAST, retries=2) as g:
        yield g


# -- the protocol codec ---------------------------------------------------------------------
def test_checksum_and_framing_round_trip():
    for payload in ["V 1.2345", "*IDN?", "OK RANGE? -10.0000 10.0000", ""]:
        line = frame_line(payload)
        assert line.endswith(b"\n")
        assert parse_line(line, require_checksum=True) == payload
        assert parse_line(line.replace(b"\n", b"\r\n"), require_checksum=True) == payload
    assert checksum("A") == "41" and checksum("AA") == "00"


@pytest.mark.parametrize(
    ("raw", "match"),
    [
        (b"OK V? 1.0000*00\n", "checksum mismatch"),
        (b"OK V? 1.0000\n", "no checksum"),
        (b"OK \xff\n", "non-ASCII"),
        (b"OK \x01*01\n", "unprintable"),
        (b"X" * 70 + b"\n", "longer than"),
    ],
)
def test_parse_line_rejects(raw, match):
    with pytest.raises(ValueError, match=match):
        parse_line(raw, require_checksum=True)


def test_device_model_replies_and_error_codes():
    dev = GalvoDeviceModel()
    idn = parse_line(dev.handle(b"*IDN?\n"), require_checksum=True)
    assert idn.startswith("OK *IDN? labkit-galvo,")
    assert parse_line(dev.handle(b"RANGE?"), require_checksum=True) == "OK RANGE? -10.0000 10.0000"
    for raw, code in [
        (b"FOO\n", 1),
        (b"V abc\n", 2),
        (b"V\n", 2),
        (b"V 10.5\n", 3),
        (b"V nan\n", 3),
        (b"V 1*00\n", 4),
        (b"V " + b"1" * 70 + b"\n", 5),
    ]:
        assert parse_line(dev.handle(raw), require_checksum=True).startswith(f"ERR {code} "), raw
    # a 12-bit DAC over 20 V: steps of 20/4095 V, applied value within half a step
    step = 20.0 / 4095
    for v in [-10.0, -3.3, 0.0, 2.5, 9.999, 10.0]:
        applied = float(parse_line(dev.handle(f"V {v}".encode()), require_checksum=True).split()[2])
        assert abs(applied - v) <= step / 2 + 1e-4
        assert dev.voltage == pytest.approx(applied, abs=1e-4)


# -- the controller over the pty ------------------------------------------------------------
def test_port_is_a_real_pty(sim):
    assert os.path.exists(sim.port) and sim.port.startswith("/dev/")
    ser = serial.Serial(sim.port, 115200, timeout=1)  # plain pyserial, like a terminal
    ser.write(b"V?\n")
    assert ser.readline() == frame_line("OK V? 0.0000")
    ser.close()


def test_identify_range_set_get(galvo, sim):
    ident = galvo.identify()
    assert (ident.vendor, ident.model) == ("labkit-galvo", "SIM-1")
    assert galvo.get_range() == (-10.0, 10.0)
    for v in [-10, -2.5, 0.0, 3.14159, 10]:
        applied = galvo.set_voltage(v)
        assert applied == pytest.approx(v, abs=20 / 4095)
        assert galvo.get_voltage() == pytest.approx(applied, abs=1e-4)
        assert sim.voltage == pytest.approx(applied, abs=1e-4)
    assert galvo.stats["retries"] == 0


def test_out_of_range_refused_before_sending(galvo, sim):
    galvo.get_range()
    n = len(sim.received)
    for bad in [10.01, -11, float("nan"), float("inf")]:
        with pytest.raises(GalvoRangeError, match="nothing was sent") as info:
            galvo.set_voltage(bad)
        assert info.value.kind == "range"
        assert isinstance(info.value, ValueError)
    assert len(sim.received) == n
    with pytest.raises(TypeError, match="volts"):
        galvo.set_voltage("1.0")


def test_user_range_is_enforced_without_asking(sim):
    with GalvoController(sim.port, timeout_s=FAST, v_range=(-5, 5)) as g:
        with pytest.raises(GalvoRangeError, match=r"-5\.\.5"):
            g.set_voltage(6)
        assert sim.received == []


@pytest.mark.parametrize("fault", ["drop", "garble", "truncate"])
def test_one_transient_fault_is_retried(galvo, sim, fault):
    galvo.get_range()
    sim.inject(fault)
    assert galvo.set_voltage(1.0) == pytest.approx(1.0, abs=0.003)
    assert galvo.stats["retries"] == 1
    # a late or stale reply never confuses the next command
    assert galvo.get_voltage() == pytest.approx(1.0, abs=0.003)


def test_persistent_timeout_raises_within_bound(galvo, sim):
    galvo.get_range()
    sim.inject("drop", count=10)
    t0 = time.monotonic()
    with pytest.raises(GalvoError, match=r"after 3 attempt\(s\): no reply within 0.2 s") as info:
        galvo.set_voltage(2.0)
    elapsed = time.monotonic() - t0
    assert info.value.kind == "timeout"
    assert elapsed < 3 * FAST + 0.5  # bounded retries, nothing hangs
    assert len(sim.received) == 1 + 3  # RANGE? then exactly 3 attempts: retries are bounded


def test_persistent_garble_raises(galvo, sim):
    galvo.get_range()
    sim.inject("garble", count=3)
    with pytest.raises(GalvoError, match="garbled reply") as info:
        galvo.get_voltage()
    assert info.value.kind == "garbled"


def test_mixed_persistent_faults_say_what_happened(galvo, sim):
    galvo.get_range()
    sim.inject("garble")
    sim.inject("truncate")
    sim.inject("drop")
    with pytest.raises(GalvoError, match="garbled.*incomplete reply.*no reply") as info:
        galvo.identify()
    assert info.value.kind == "garbled"


def test_device_error_reply_is_not_retried(galvo, sim):
    galvo.get_range()
    sim.inject("error")
    n = len(sim.received)
    with pytest.raises(GalvoError, match=r"refused 'V 1.0000': error 6 \(device fault\)") as info:
        galvo.set_voltage(1.0)
    assert (info.value.kind, info.value.code) == ("device", 6)
    assert len(sim.received) == n + 1


def test_device_rejects_out_of_range_even_if_host_thinks_otherwise(sim):
    with GalvoController(sim.port, timeout_s=FAST, v_range=(-20, 20)) as g:
        with pytest.raises(GalvoError, match="error 3 .out of range") as info:
            g.set_voltage(15)
        assert info.value.code == 3


def test_vanished_port_raises_disconnected(galvo, sim):
    galvo.set_voltage(1.0)
    sim.inject("disconnect")
    t0 = time.monotonic()
    with pytest.raises(GalvoError, match="vanished|no reply") as info:
        galvo.set_voltage(2.0)
        galvo.set_voltage(3.0)  # if the first was only timed out, the second sees the hangup
    assert time.monotonic() - t0 < 4 * FAST * 3
    assert info.value.kind in ("disconnected", "timeout")
    with pytest.raises(GalvoError, match="vanished|closed"):
        galvo.get_voltage()


def test_disconnect_between_commands(galvo, sim):
    galvo.set_voltage(1.0)
    sim.disconnect()
    with pytest.raises(GalvoError, match="vanished") as info:
        galvo.get_voltage()
    assert info.value.kind == "disconnected"
    assert galvo.closed
    with pytest.raises(GalvoError, match="closed"):
        galvo.get_voltage()


def test_missing_port_raises_open_error():
    with pytest.raises(GalvoError, match="cannot open galvo port") as info:
        GalvoController("/dev/does-not-exist-labkit", timeout_s=FAST)
    assert info.value.kind == "open"


def test_controller_validates_arguments(sim):
    with pytest.raises(TypeError, match="port"):
        GalvoController(3)
    with pytest.raises(ValueError, match="timeout_s"):
        GalvoController(sim.port, timeout_s=0)
    with pytest.raises(ValueError, match="retries"):
        GalvoController(sim.port, retries=-1)
    with pytest.raises(ValueError, match="v_range"):
        GalvoController(sim.port, v_range=(5, -5))


def test_latency_below_timeout_is_fine_above_is_a_timeout(sim):
    sim.latency_s = 0.02
    with GalvoController(sim.port, timeout_s=FAST, retries=0) as g:
        assert g.get_voltage() == 0.0
        sim.latency_s = FAST + 0.1
        with pytest.raises(GalvoError, match="no reply"):
            g.get_voltage()


def test_close_is_idempotent(sim):
    g = GalvoController(sim.port, timeout_s=FAST)
    g.close()
    g.close()
    assert "closed" in repr(g)


# -- socket:// ----------------------------------------------------------------------------
def test_simulator_socket_mode():
    with SimulatedGalvo(mode="socket") as sim:
        assert sim.port.startswith("socket://127.0.0.1:")
        with GalvoController(sim.port, timeout_s=FAST) as g:
            assert g.identify().model == "SIM-1"
            assert g.set_voltage(-4.0) == pytest.approx(-4.0, abs=0.003)
            sim.inject("garble")
            assert g.get_voltage() == pytest.approx(-4.0, abs=0.003)
            sim.disconnect()
            with pytest.raises(GalvoError, match="vanished|no reply"):
                g.get_voltage()
                g.get_voltage()


def test_socket_url_with_a_tiny_independent_server():
    """A minimal TCP server written here (not the simulator) speaking the protocol."""
    dev = GalvoDeviceModel(v_range=(-5.0, 5.0))
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]

    def serve():
        conn, _ = srv.accept()
        f = conn.makefile("rb")
        for line in f:
            conn.sendall(dev.handle(line))
        conn.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    with GalvoController(f"socket://127.0.0.1:{port}", timeout_s=1.0) as g:
        assert g.get_range() == (-5.0, 5.0)
        assert g.set_voltage(4.5) == pytest.approx(4.5, abs=0.002)
        with pytest.raises(GalvoRangeError):
            g.set_voltage(5.5)
    t.join(timeout=2)
    srv.close()


def test_simulator_rejects_unknown_fault(sim):
    with pytest.raises(ValueError, match="unknown fault"):
        sim.inject("explode")
    with pytest.raises(ValueError, match="count"):
        sim.inject("drop", count=0)


# -- hardware ------------------------------------------------------------------------------
@pytest.mark.hardware
def test_real_galvo():
    port = os.environ.get("LABKIT_GALVO_PORT")
    if not port:
        pytest.skip("set LABKIT_GALVO_PORT to the galvo's serial port")
    with GalvoController(port, boot_s=2.0) as g:
        ident = g.identify()
        assert ident.vendor == "labkit-galvo"
        lo, hi = g.get_range()
        for v in [lo, 0.0, hi, 0.0]:
            applied = g.set_voltage(v)
            assert g.get_voltage() == pytest.approx(applied, abs=1e-3)


# -- the reference firmware in simavr ------------------------------------------------------
def _firmware_sim(tmp_path_factory):
    """Paths of the simavr harness and the firmware ELF (from .ci/firmware.sh, or built here)."""
    import shutil
    import subprocess
    from pathlib import Path

    elf, sim = os.environ.get("LABKIT_FIRMWARE_ELF"), os.environ.get("LABKIT_FIRMWARE_SIM")
    if elf and sim:
        return elf, sim
    if not (shutil.which("avr-gcc") and os.path.isdir("/usr/include/simavr")):
        pytest.skip("needs gcc-avr, avr-libc, simavr and libsimavr-dev (see .ci/firmware.sh)")
    root = Path(__file__).resolve().parents[1] / "firmware"
    out = tmp_path_factory.mktemp("firmware")
    elf, sim = str(out / "galvo.elf"), str(out / "galvo_sim")
    subprocess.run(
        [
            "avr-gcc",
            "-mmcu=atmega328p",
            "-DF_CPU=16000000UL",
            "-Os",
            "-std=c11",
            "-o",
            elf,
            str(root / "galvo" / "galvo.c"),
        ],
        check=True,
    )
    subprocess.run(
        [
            "gcc",
            "-O2",
            "-I/usr/include/simavr",
            "-o",
            sim,
            str(root / "sim" / "galvo_sim.c"),
            "-lsimavrparts",
            "-lsimavr",
            "-lelf",
            "-lpthread",
            "-lutil",
        ],
        check=True,
    )
    return elf, sim


@pytest.fixture(scope="module")
def firmware_port(tmp_path_factory):
    import subprocess

    elf, sim = _firmware_sim(tmp_path_factory)
    log_path = tmp_path_factory.mktemp("simavr") / "stderr.txt"
    log = open(log_path, "w")  # a file, not a pipe: a pipe nobody reads fills up and blocks
    proc = subprocess.Popen([sim, elf], stdout=subprocess.PIPE, stderr=log, text=True)
    port = None
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if line.startswith("PORT "):
            port = line.split()[1]
            break
        if not line and proc.poll() is not None:
            break
    if port is None:
        proc.kill()
        log.close()
        pytest.fail(f"simavr harness did not start: {log_path.read_text()}")
    yield port, proc, log_path
    proc.terminate()
    proc.wait(timeout=5)
    proc.stdout.close()
    log.close()


def _last_dac_code(log_path):
    deadline = time.monotonic() + 2
    while time.monotonic() < deadline:
        lines = [ln for ln in log_path.read_text().splitlines() if ln.startswith("DAC ")]
        if lines:
            return int(lines[-1].split()[1])
        time.sleep(0.01)
    return None


@pytest.mark.slow
def test_firmware_in_simavr_speaks_the_protocol(firmware_port):
    port, proc, log_path = firmware_port
    sim_model = GalvoDeviceModel()
    with GalvoController(port, timeout_s=2.0) as g:
        ident = g.identify()
        assert (ident.vendor, ident.model) == ("labkit-galvo", "UNO-MCP4922")
        assert g.get_range() == (-10.0, 10.0)
        for v in [-10.0, -3.3, 0.0, 0.001, 2.5, 9.999, 10.0]:
            applied = g.set_voltage(v)
            # the firmware quantises exactly like the simulator (12-bit DAC)
            expected = parse_line(sim_model.handle(f"V {v:.4f}".encode()), require_checksum=True)
            assert f"OK V {applied:.4f}" == expected
            assert g.get_voltage() == applied
            # and that code really went to the MCP4922 over SPI
            time.sleep(0.05)
            assert _last_dac_code(log_path) == round((v + 10) / 20 * 4095)
        with pytest.raises(GalvoRangeError):
            g.set_voltage(10.5)
        ser = g._ser
        for raw, code in [
            (b"FOO\n", 1),
            (b"V abc\n", 2),
            (b"V\n", 2),
            (b"V 11\n", 3),
            (b"V 1*00\n", 4),
            (b"X" * 70 + b"\n", 5),
        ]:
            ser.write(raw)
            reply = parse_line(ser.readline(), require_checksum=True)
            assert reply.startswith(f"ERR {code} "), (raw, reply)
    assert proc.poll() is None
