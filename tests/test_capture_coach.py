"""Capture coaching on rendered boards with known poses."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from labkit.capture import BoardScene, CaptureCoach, CaptureSession, VirtualCamera, coverage_poses
from labkit.capture.coach import TILT_DIRECTIONS
from labkit.capture.coach_widget import PANEL_CLASS, CoachPanel
from labkit.capture.virtual import default_camera
from labkit.cli import main as labkit_main
from labkit.geometry import RigidTransform

SIZE = (480, 360)


@pytest.fixture(scope="module")
def cam():
    return default_camera(SIZE)


@pytest.fixture(scope="module")
def session_frames(cam):
    """A scripted good session: corners, centre, four 40-degree tilts; each pose twice."""
    scene = BoardScene((9, 6), 25.0, supersample=2, use_synthetic=False)
    poses = coverage_poses(cam, (9, 6), 25.0)
    vc = VirtualCamera(cam, scene, poses)
    return list(vc.frames()), poses


def _true_tilt(T):
    n = T.R[:, 2]
    return np.degrees(np.arccos(abs(n[2])))


def test_good_session_is_coached_as_expected(cam, session_frames):
    frames, poses = session_frames
    coach = CaptureCoach((9, 6), square_size=25.0, camera=cam, target_frames=9)
    fb = [coach.update(f) for f in frames]
    assert all(f.found for f in fb)
    # the first view of each pose moved from the previous one: wait for a still board
    assert [f.reason for f in fb[0::2]] == ["hold the board still"] * 9
    kept = [f for f in fb if f.accepted]
    assert len(kept) == 9 and all(f.accepted for f in fb[1::2])
    assert "first close-up" in fb[1].reason
    assert all("new cell" in f.reason for f in fb[3:10:2])
    directions = [f.tilt_direction for f in fb[11::2]]
    assert directions == [
        "right edge nearer",
        "left edge nearer",
        "top edge nearer",
        "bottom edge nearer",
    ]
    for f, T in zip(fb, poses, strict=True):  # with the true camera, solvePnP finds the tilt
        # near 0 deg the tilt is ill-conditioned (error ~ sqrt(corner noise)): a looser bound
        tol = 1.0 if _true_tilt(T) > 20 else 8.0
        assert f.tilt_deg == pytest.approx(_true_tilt(T), abs=tol)
        centre = T.apply([[100.0, 62.5, 0.0]])[0]
        assert f.distance == pytest.approx(np.linalg.norm(centre), rel=0.01)
        assert f.edge_width_px < 3.0 and f.motion_px in (None, 0.0) or f.motion_px > 1.0
    assert coach.heatmap().sum() == 54 * 9
    assert coach.coverage >= 0.7
    assert coach.done and coach.missing() == ()
    assert kept[-1].missing == () and "collection complete" in kept[-1].message
    s = coach.summary()
    assert s["n_accepted"] == 9 and sorted(s["tilts_seen"]) == sorted(TILT_DIRECTIONS)


def test_missing_views_are_named(cam, session_frames):
    frames, _ = session_frames
    coach = CaptureCoach((9, 6), square_size=25.0, target_frames=20)
    assert any("top-left corner" in m for m in coach.missing())
    assert any("close-up" in m for m in coach.missing())
    coach.update(frames[0])
    fb = coach.update(frames[1])  # only the fronto-parallel centre close-up
    assert fb.accepted
    missing = " | ".join(fb.missing)
    for d in TILT_DIRECTIONS:
        assert f"tilt the board about 45 degrees with its {d}" in missing
    assert "corner of the image" in missing and "close-up" not in missing
    assert "19 more good frame(s)" in missing
    assert not coach.done


def test_duplicate_view_adds_nothing(session_frames):
    frames, _ = session_frames
    coach = CaptureCoach((9, 6))
    coach.update(frames[0])
    assert coach.update(frames[1]).accepted
    again = coach.update(frames[1])
    assert not again.accepted and "adds nothing new" in again.reason


def test_blurry_board_is_rejected(session_frames):
    frames, _ = session_frames
    blurred = cv2.GaussianBlur(frames[1], (0, 0), 2.5)
    coach = CaptureCoach((9, 6))
    coach.update(blurred)
    fb = coach.update(blurred)
    assert fb.found and not fb.accepted and "blurry" in fb.reason
    assert fb.edge_width_px > 3.0


def test_moving_board_is_rejected(cam):
    scene = BoardScene((9, 6), 25.0, supersample=1, use_synthetic=False)
    base = coverage_poses(cam, (9, 6), 25.0, repeat=1)[0]
    poses = [RigidTransform(base.R, base.t + [3.0 * k, 0, 0]) for k in range(3)]
    coach = CaptureCoach((9, 6))
    fb = [coach.update(f) for f in VirtualCamera(cam, scene, poses).frames()]
    assert [f.accepted for f in fb] == [False, False, False]
    assert all(f.motion_px is None or f.motion_px > 1.0 for f in fb)


def test_no_board_and_size_change():
    coach = CaptureCoach("9x6")
    fb = coach.update(np.full((240, 320), 128, np.uint8))
    assert not fb.found and not fb.accepted and "no board found" in fb.reason
    with pytest.raises(ValueError, match="frame size"):
        coach.update(np.zeros((100, 100), np.uint8))
    with pytest.raises(ValueError, match="pattern_size"):
        CaptureCoach("1x6")


def test_overlay_and_color_input(session_frames):
    frames, _ = session_frames
    coach = CaptureCoach((9, 6))
    bgr = cv2.cvtColor(frames[1], cv2.COLOR_GRAY2BGR)
    coach.update(bgr)
    fb = coach.update(bgr)
    img = coach.overlay(bgr, fb)
    assert img.shape == (*frames[1].shape, 3) and img.dtype == np.uint8
    assert fb.accepted and "accepted=True" in repr(fb)


def test_panel_steps_and_saves_kept_frames(cam, session_frames, tmp_path):
    frames, _ = session_frames
    from labkit.capture import ImageFilesCamera

    for i, f in enumerate(frames[:4]):
        cv2.imwrite(str(tmp_path / f"f{i}.png"), f)
    session = CaptureSession(tmp_path / "out")
    panel = CoachPanel(
        ImageFilesCamera(sorted(tmp_path.glob("f*.png"))),
        CaptureCoach((9, 6), square_size=25.0),
        session=session,
    )
    assert PANEL_CLASS in panel.widget._dom_classes
    results = [panel.step() for _ in range(5)]
    assert [r.accepted for r in results[:4]] == [False, True, False, True]
    assert results[4] is None and "no more frames" in panel.status.value
    assert len(session) == 2 and panel.preview.value[:4] == b"\x89PNG"
    assert "2</b> frame(s) kept" in panel.counter.value
    rec = session.frames[0]
    assert rec["coach"]["tilt_direction"] == "flat" and len(rec["corners_px"]) == 54


def test_cli_camera_on_an_image_folder(session_frames, tmp_path, capsys):
    frames, _ = session_frames
    src = tmp_path / "shots"
    src.mkdir()
    for i, f in enumerate(frames[:4] + frames[10:12]):  # centre, a corner, one tilt
        cv2.imwrite(str(src / f"shot{i:02d}.png"), f)
    out = tmp_path / "out"
    rc = labkit_main(
        [
            "capture",
            "camera",
            "--source",
            str(src),
            "--board",
            "9x6",
            "--square-size",
            "25",
            "--out",
            str(out),
            "--target-frames",
            "3",
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0 and "kept #3" in text and "hold the board still" in text
    assert "still missing: cover the top-right corner of the image" in text
    m = json.loads((out / "manifest.json").read_text())
    assert len(m["frames"]) == 3 and not m["complete"]
    assert m["coach"]["tilts_seen"] == ["right edge nearer"]


def test_cli_camera_resume_remembers_kept_views(session_frames, tmp_path, capsys):
    frames, _ = session_frames
    out = tmp_path / "out"
    for part, picks in enumerate([(0, 1), (0, 1, 10, 11)]):
        src = tmp_path / f"shots{part}"
        src.mkdir()
        for i, k in enumerate(picks):
            cv2.imwrite(str(src / f"s{i}.png"), frames[k])
        rc = labkit_main(
            [
                "capture",
                "camera",
                "--source",
                str(src),
                "--board",
                "9x6",
                "--out",
                str(out),
                "--target-frames",
                "2",
            ]
        )
        assert rc == 0
    first, second = capsys.readouterr().out.split("capturing into")[1:]
    assert "kept #1" in first and "adds nothing new" not in first
    # second run: the centre view is already in the session, only the tilted one is new
    assert "(1 frame(s) already there)" in second
    assert "adds nothing new" in second and "kept #2: new tilt" in second
    m = json.loads((out / "manifest.json").read_text())
    assert len(m["frames"]) == 2 and m["coach"]["n_accepted"] == 2
    coach = CaptureCoach((9, 6))
    with pytest.raises(ValueError, match="expected 54 corners"):
        coach.remember(np.zeros((5, 2)), SIZE)
