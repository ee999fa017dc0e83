"""``labkit capture``: coached board capture from a camera, or a galvo scan.

Examples::

    labkit capture camera --source 0 --board 9x6 --square-size 25 --out shots/
    labkit capture camera --source virtual --board 9x6 --out /tmp/demo
    labkit capture scan --port /dev/ttyACM0 --source 0 --voltages -10:10:21 --out scan/
    labkit capture scan --port sim --source virtual --voltages -10:10:21 \
        --positions 0:25:6 --out /tmp/scan
    labkit capture scan --port sim --source virtual --bench paper --voltages -5:5:6 \
        --positions 0:25:6 --out /tmp/galvo      # lab 05's bench (labkit.synthetic.galvo)

``--port sim`` starts a simulated galvo on a pseudo-terminal; with ``--source virtual`` the
whole bench (camera, galvo, laser plane, stage) is simulated and the manifest holds the truth.
Interrupted captures keep every saved frame; run the same command again to resume.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import Any

__all__ = ["add_arguments", "run", "ManualStage"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``camera`` and ``scan`` sub-subcommands."""
    sub = parser.add_subparsers(dest="mode", metavar="MODE", required=True)
    cam = sub.add_parser("camera", help="coached capture of chessboard views for a calibration")
    cam.add_argument(
        "--source",
        required=True,
        help="device index, /dev/video*, video file, image folder, glob or 'virtual'",
    )
    cam.add_argument("--board", required=True, help="inner corners, e.g. 9x6")
    cam.add_argument("--out", required=True, help="session folder (resumed if it exists)")
    cam.add_argument("--square-size", type=float, default=1.0, help="square side (e.g. mm)")
    cam.add_argument("--target-frames", type=int, default=15, help="frames to collect")
    cam.add_argument("--max-frames", type=int, default=None, help="stop after reading this many")
    cam.add_argument("--timeout", type=float, default=5.0, help="camera timeout (s)")
    cam.add_argument("--width", type=int, default=None)
    cam.add_argument("--height", type=int, default=None)
    cam.add_argument("--quiet", action="store_true", help="print only kept frames and the summary")

    sc = sub.add_parser("scan", help="step a galvo through voltages and grab a frame at each")
    sc.add_argument("--port", required=True, help="serial port or URL of the galvo, or 'sim'")
    sc.add_argument("--source", required=True, help="camera source, or 'virtual' with --port sim")
    sc.add_argument("--voltages", required=True, help="start:stop:count (inclusive) or a,b,c")
    sc.add_argument("--out", required=True, help="session folder (resumed if it exists)")
    sc.add_argument("--settle", type=float, default=0.05, help="wait after each step (s)")
    sc.add_argument(
        "--positions",
        default=None,
        help="stage positions start:stop:count (mm); needs --manual-stage or the virtual bench",
    )
    sc.add_argument(
        "--manual-stage",
        action="store_true",
        help="prompt to move the stage by hand at each position",
    )
    sc.add_argument(
        "--bench",
        default=None,
        choices=("paper", "seed", "ideal", "misaligned_stage", "mirror_offset"),
        help="with --port sim --source virtual: the galvo bench of lab 05 "
        "(labkit.synthetic.galvo) instead of the default stripe scene",
    )
    sc.add_argument(
        "--noise", type=float, default=0.0, help="virtual bench: image noise (grey levels)"
    )
    sc.add_argument("--baud", type=int, default=115200)
    sc.add_argument("--timeout", type=float, default=1.0, help="galvo reply timeout (s)")
    sc.add_argument("--discard", type=int, default=0, help="frames to drop after settling")
    sc.add_argument("--width", type=int, default=None, help="frame width (device or virtual bench)")
    sc.add_argument("--height", type=int, default=None, help="frame height")
    # let `--voltages -10:10:21` through: argparse only treats plain numbers like "-10" as
    # values, and would take "-10:10:21" for an option (this parser has no such options)
    sc._negative_number_matcher = re.compile(r"^-\.?\d")  # noqa: SLF001


class ManualStage:
    """A stage moved by hand: :meth:`move_to` asks the user and waits for Enter."""

    def __init__(self, ask: Any = input) -> None:
        self._ask = ask
        self.position: float | None = None

    def move_to(self, position: float) -> float:
        """Prompt for the move; return the position."""
        self._ask(f"move the stage to {position:g} mm, then press Enter ")
        self.position = float(position)
        return self.position

    def info(self) -> dict[str, Any]:
        """Manifest entry."""
        return {"kind": "manual-stage"}


def _run_camera(args: argparse.Namespace) -> int:
    from labkit.capture.camera import CameraError, open_camera
    from labkit.capture.coach import CaptureCoach
    from labkit.capture.session import CaptureSession

    coach = CaptureCoach(args.board, square_size=args.square_size, target_frames=args.target_frames)
    with open_camera(
        args.source, width=args.width, height=args.height, timeout_s=args.timeout
    ) as cam:
        session = CaptureSession(
            args.out,
            camera=cam.info(),
            meta={
                "kind": "board-capture",
                "board": list(coach.pattern_size),
                "square_size": args.square_size,
            },
        )
        for rec in session.frames:  # resuming: the coach remembers what is already there
            if rec.get("corners_px") and rec.get("shape"):
                coach.remember(rec["corners_px"], (rec["shape"][1], rec["shape"][0]))
        print(f"capturing into {args.out} ({len(session)} frame(s) already there); Ctrl-C to stop")
        n_read = 0
        last_reason = None
        try:
            for image in cam.frames(args.max_frames):
                n_read += 1
                fb = coach.update(image)
                if fb.accepted:
                    session.add(
                        image,
                        coach={
                            "reason": fb.reason,
                            "tilt_deg": fb.tilt_deg,
                            "tilt_direction": fb.tilt_direction,
                            "distance": fb.distance,
                            "area_fraction": fb.area_fraction,
                            "edge_width_px": fb.edge_width_px,
                        },
                        corners_px=fb.corners,
                    )
                    print(f"[{n_read:5d}] kept #{len(session)}: {fb.reason}")
                elif not args.quiet and fb.reason != last_reason:
                    print(f"[{n_read:5d}] {fb.reason}")
                last_reason = fb.reason
                if coach.done:
                    print("collection complete")
                    break
        except KeyboardInterrupt:
            print("stopped by the user")
        except CameraError as exc:
            print(f"camera error: {exc}", file=sys.stderr)
            session.update(coach=coach.summary())
            print(f"{len(session)} frame(s) are safe in {args.out}", file=sys.stderr)
            return 1
        session.update(coach=coach.summary(), complete=coach.done)
    missing = coach.missing()
    print(f"{len(session)} frame(s) in {args.out}; coverage {coach.coverage:.0%}")
    for m in missing:
        print(f"  still missing: {m}")
    if len(session):  # the hand-off: the session holds the board and the square size
        print(f"next: labkit calibrate --images {args.out} --out camera.yml --report report")
    return 0 if len(session) else 1


def _run_scan(args: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from labkit.capture.camera import CameraError, open_camera
    from labkit.capture.galvo import GalvoController, GalvoError
    from labkit.capture.scan import parse_range, scan

    voltages = parse_range(args.voltages)
    positions = parse_range(args.positions) if args.positions else None
    with ExitStack() as stack:
        stage: Any = None  # a SimulatedStage, a ManualStage, or none
        camera: Any
        meta: dict[str, Any] = {}
        if args.port == "sim" and args.source == "virtual":
            from labkit.capture.laser import VirtualScanner

            size = (args.width or 640, args.height or round((args.width or 640) * 3 / 4))
            if args.bench is not None:
                bench = stack.enter_context(
                    VirtualScanner(bench=args.bench, noise_std=args.noise, rng=0)
                )
            else:
                bench = stack.enter_context(VirtualScanner(image_size=size))
            port, camera = bench.port, bench.camera
            meta["truth"] = bench.truth()
            if positions is not None:
                stage = bench.stage
        else:
            if args.port == "sim":
                from labkit.capture.simulated_galvo import SimulatedGalvo

                port = stack.enter_context(SimulatedGalvo()).port
            else:
                port = args.port
            camera = stack.enter_context(
                open_camera(args.source, width=args.width, height=args.height)
            )
            if positions is not None:
                if not args.manual_stage:
                    print(
                        "--positions needs --manual-stage (no stage driver) or "
                        "--port sim --source virtual",
                        file=sys.stderr,
                    )
                    return 2
                stage = ManualStage()
        try:
            galvo = stack.enter_context(
                GalvoController(port, baudrate=args.baud, timeout_s=args.timeout)
            )
            n_total = len(voltages) * (len(positions) if positions else 1)

            def progress(rec: dict[str, Any]) -> None:
                pos = "" if rec["position"] is None else f" at {rec['position']:g} mm"
                print(f"frame {rec['index'] + 1}/{n_total}: {rec['voltage']:+.3f} V{pos}")

            session = scan(
                galvo,
                camera,
                voltages,
                settle_s=args.settle,
                out=args.out,
                stage=stage,
                positions=positions,
                discard_frames=args.discard,
                meta=meta,
                progress=progress,
            )
        except (GalvoError, CameraError, ValueError) as exc:
            print(f"scan failed: {exc}", file=sys.stderr)
            for note in getattr(exc, "__notes__", []):
                print(note, file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("stopped by the user; run the same command again to resume", file=sys.stderr)
            return 130
    print(f"scan complete: {len(session)} frame(s) in {args.out}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``labkit capture camera|scan``."""
    if args.mode == "camera":
        return _run_camera(args)
    return _run_scan(args)
