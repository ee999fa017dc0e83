"""The capture coach as an ipywidgets panel: live preview, coverage, what to show next.

>>> from labkit.capture import VirtualCamera, CaptureCoach
>>> from labkit.capture.coach_widget import CoachPanel
>>> panel = CoachPanel(VirtualCamera.demo(), CaptureCoach("9x6", square_size=25.0))
>>> panel.step().reason
'hold the board still'

In a notebook, display ``panel.widget`` and press *Start* (or call ``panel.start()``); frames
are read in a background thread, and each kept frame is saved to ``session`` if one is given.
"""

from __future__ import annotations

import html
import threading
from typing import Any

import cv2
import ipywidgets as widgets

from labkit.capture.camera import CameraError, EndOfStream
from labkit.capture.coach import CaptureCoach, CoachFeedback

__all__ = ["CoachPanel", "PANEL_CLASS", "virtual_board_panel"]

#: CSS class of the panel's outer box (browser tests find it by this).
PANEL_CLASS = "labkit-capture-coach"


class CoachPanel:
    """A live capture-coaching panel.

    Parameters
    ----------
    camera : Camera
        Any :func:`~labkit.capture.open_camera` camera.
    coach : CaptureCoach
        The decision rules (pattern size, gates, targets).
    session : CaptureSession, optional
        Where kept frames are saved (with the coach's measurements).
    preview_width : int, optional
        Width of the preview image in the notebook (pixels).
    """

    def __init__(
        self, camera: Any, coach: CaptureCoach, *, session: Any = None, preview_width: int = 480
    ) -> None:
        self.camera = camera
        self.coach = coach
        self.session = session
        self.last: CoachFeedback | None = None
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self.preview = widgets.Image(
            format="png", layout=widgets.Layout(width=f"{preview_width}px")
        )
        self.status = widgets.HTML("press Start (or call step())")
        self.todo = widgets.HTML()
        self.counter = widgets.HTML()
        self.start_button = widgets.Button(description="Start", icon="play", button_style="success")
        self.stop_button = widgets.Button(description="Stop", icon="stop", disabled=True)
        self.step_button = widgets.Button(description="One frame", icon="step-forward")
        self.start_button.on_click(lambda _b: self.start())
        self.stop_button.on_click(lambda _b: self.stop())
        self.step_button.on_click(lambda _b: self.step())
        controls = widgets.HBox([self.start_button, self.stop_button, self.step_button])
        side = widgets.VBox(
            [self.counter, widgets.HTML("<b>Still missing</b>"), self.todo],
            layout=widgets.Layout(min_width="260px", padding="0 0 0 12px"),
        )
        self.widget = widgets.VBox([controls, widgets.HBox([self.preview, side]), self.status])
        self.widget.add_class(PANEL_CLASS)
        self._render_todo()

    def _ipython_display_(self) -> None:  # pragma: no cover - notebook only
        from IPython.display import display

        display(self.widget)

    def _render_todo(self) -> None:
        items = "".join(f"<li>{html.escape(m)}</li>" for m in self.coach.missing())
        self.todo.value = f"<ul>{items}</ul>" if items else "<p>Collection complete.</p>"
        self.counter.value = (
            f"<b>{len(self.coach.accepted)}</b> frame(s) kept, coverage "
            f"<b>{self.coach.coverage:.0%}</b>"
        )

    def step(self) -> CoachFeedback | None:
        """Read one frame, coach it, save it if kept, refresh the panel. None at stream end."""
        with self._lock:
            try:
                image = self.camera.read()
            except EndOfStream:
                self.status.value = "the camera has no more frames"
                return None
            except CameraError as exc:
                self.error = str(exc)
                msg = html.escape(str(exc))
                self.status.value = f"<span style='color:#b00'>camera error: {msg}</span>"
                raise
            fb = self.coach.update(image)
            if fb.accepted and self.session is not None:
                self.session.add(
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
            self.last = fb
            ok, png = cv2.imencode(".png", self.coach.overlay(image, fb))
            if ok:
                self.preview.value = png.tobytes()
            color = "#070" if fb.accepted else "#a60"
            self.status.value = f"<span style='color:{color}'>{html.escape(fb.message)}</span>"
            self._render_todo()
            return fb

    def _loop(self) -> None:
        try:
            while not self._stop.is_set():
                if self.step() is None or self.coach.done:
                    break
        except CameraError:
            pass
        finally:
            self.start_button.disabled = False
            self.stop_button.disabled = True

    def start(self) -> None:
        """Coach frames in a background thread until Stop, the stream ends or nothing is missing."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self.start_button.disabled = True
        self.stop_button.disabled = False
        self._thread = threading.Thread(target=self._loop, name="labkit-coach", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the background loop (waits for the current frame)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)


def virtual_board_panel(
    pattern_size: tuple[int, int] = (9, 6),
    square_size: float = 25.0,
    *,
    image_size: tuple[int, int] = (640, 480),
    session: Any = None,
) -> CoachPanel:
    """Build a coaching panel on a virtual camera whose board moves with sliders (no hardware).

    Moving a slider renders the board at the new pose and coaches that frame (it moved, so
    it is not kept); *One frame* then grabs the board standing still. Self-learners can
    practise the capture rules before they meet a real camera.

    Examples
    --------
    >>> panel = virtual_board_panel(image_size=(320, 240))
    >>> panel.sliders["tilt_y"].value = 40   # turn the board: the coach sees it move
    >>> panel.last.reason
    'hold the board still'
    >>> fb = panel.step()                   # now still: kept, for coverage and the tilt
    >>> fb.accepted, fb.tilt_direction
    (True, 'right edge nearer')
    """
    import numpy as np

    from labkit.capture.virtual import BoardScene, VirtualCamera, default_camera
    from labkit.geometry import R_from_euler, RigidTransform

    cam = default_camera(image_size)
    scene = BoardScene(pattern_size, square_size, supersample=1, use_synthetic=False)
    vc = VirtualCamera(cam, scene)
    w, h = image_size
    cols, rows = scene.pattern_size
    centre = np.array([(cols - 1) * square_size / 2, (rows - 1) * square_size / 2, 0.0])
    z0 = cam.fx * (cols + 3) * square_size / w  # the whole board spans the image width

    def slider(name: str, lo: float, hi: float, value: float, step: float) -> widgets.FloatSlider:
        return widgets.FloatSlider(
            value=value, min=lo, max=hi, step=step, description=name, continuous_update=False
        )

    sliders = {
        "tilt_x": slider("tilt x (deg)", -60, 60, 0, 1),
        "tilt_y": slider("tilt y (deg)", -60, 60, 0, 1),
        "spin": slider("spin (deg)", -45, 45, 0, 1),
        "u": slider("across", 0.05, 0.95, 0.5, 0.01),
        "v": slider("down", 0.05, 0.95, 0.5, 0.01),
        "distance": slider("distance", 0.5, 3.0, 1.5, 0.05),
    }

    def pose() -> RigidTransform:
        R = R_from_euler(
            "xyz", [sliders[k].value for k in ("tilt_x", "tilt_y", "spin")], degrees=True
        )
        ray = cam.unproject([[sliders["u"].value * (w - 1), sliders["v"].value * (h - 1)]])[0]
        z = sliders["distance"].value * z0
        return RigidTransform(R, z * ray / ray[2] - R @ centre)

    coach = CaptureCoach(pattern_size, square_size=square_size, camera=cam)
    panel = CoachPanel(vc, coach, session=session)
    vc.pose = pose()

    def moved(_change: Any) -> None:
        vc.pose = pose()
        panel.step()

    for s in sliders.values():
        s.observe(moved, names="value")
    panel.sliders = sliders  # type: ignore[attr-defined]
    panel.widget.children = (
        widgets.HBox(
            [widgets.VBox(list(sliders.values())[:3]), widgets.VBox(list(sliders.values())[3:])]
        ),
        *panel.widget.children,
    )
    panel.start_button.layout.display = "none"  # frames come from the sliders
    panel.stop_button.layout.display = "none"
    panel.step()
    return panel
