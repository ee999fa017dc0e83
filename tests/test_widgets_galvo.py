"""Lab 05's explorer (labkit.widgets.galvo_bench): state, drawing and the live widget."""

from __future__ import annotations

import pytest

from labkit.widgets import MAIN_WIDGET_CLASS
from labkit.widgets.galvo_bench import (
    draw_galvo_bench,
    galvo_bench_explorer,
    galvo_bench_state,
    stripe_png,
)


def test_state_reads_out_the_calibration_against_the_truth():
    st = galvo_bench_state(noise_px=0.0)
    assert abs(st.a_error_pct) < 1e-7 and st.origin_error_mm < 1e-6
    assert abs(st.ball_error_mm) < 0.05  # exact stripes: the ball measures itself
    assert st.image.shape == (480, 640) and len(st.centres) > 200
    tilted = galvo_bench_state(stage_tilt_deg=10.0, noise_px=0.0)
    assert tilted.a_error_pct < -0.1 and tilted.origin_error_mm > 1.0
    spec = galvo_bench_state(use_spec_a=True, noise_px=0.0)
    assert spec.a_used == 1.0 and abs(spec.ball_error_mm) > 5 * abs(st.ball_error_mm)


def test_drawings():
    st = galvo_bench_state()
    assert len(draw_galvo_bench(st).axes) == 2
    assert len(draw_galvo_bench(st, part="image").axes) == 1
    assert stripe_png(st).startswith(b"\x89PNG")
    with pytest.raises(ValueError, match="part"):
        draw_galvo_bench(st, part="all")


def test_widget_redraws_resets_and_carries_the_main_class():
    box = galvo_bench_explorer()
    assert MAIN_WIDGET_CLASS in box._dom_classes
    hint, volts, position, tilt, noise, spec, reset, readout, out = box.children
    assert "Try this" in hint.value
    before = readout.value
    tilt.value = 6.0
    assert readout.value != before
    volts.value = -2.0
    reset.click()
    assert volts.value == 1.0 and tilt.value == 0.0 and readout.value == before
