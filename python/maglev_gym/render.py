"""A side view of the guideway and the train as an RGB image, drawn with numpy only."""

from __future__ import annotations

import numpy as np

from . import _core

WIDTH, HEIGHT = 640, 240
_SKY = np.array([232, 240, 250], dtype=np.uint8)
_GROUND = np.array([190, 175, 150], dtype=np.uint8)
_BEAM = np.array([110, 110, 120], dtype=np.uint8)
_PIER = np.array([80, 80, 90], dtype=np.uint8)
_CAR = np.array([40, 90, 170], dtype=np.uint8)
_CAR_OFF = np.array([120, 150, 200], dtype=np.uint8)
_CAR_LOST = np.array([200, 40, 40], dtype=np.uint8)
_MAGNET = np.array([30, 30, 30], dtype=np.uint8)


def _fill(img: np.ndarray, x0: int, x1: int, y0: int, y1: int, colour: np.ndarray) -> None:
    h, w = img.shape[:2]
    x0, x1 = max(0, x0), min(w, x1)
    y0, y1 = max(0, y0), min(h, y1)
    if x0 < x1 and y0 < y1:
        img[y0:y1, x0:x1] = colour


def render_side_view(core: "_core.Core", index: int = 0) -> np.ndarray:
    """Image (HEIGHT, WIDTH, 3) uint8 of environment ``index`` of ``core``.

    The view spans from 0.35 L before the span to 0.35 L after it (on a line of spans, L is the
    line's length and a pier stands between every two spans). Deflections are exaggerated
    so that the reference deflection p0 L^3 / (48 EI) is 12 px; gaps are drawn as
    2 + 6 h / h0 px. Vehicles on the span are dark blue, off the span light blue, red once
    their gap has left (0, 2 h0)."""
    view = core.side_view(index, WIDTH)
    xs, u, pos = (np.asarray(view[k], np.float64) for k in ("x", "deflection", "position"))
    gaps, on = np.asarray(view["gap"], np.float64), np.asarray(view["on_span"], bool)
    spec = core.spec
    length = spec["span_length"]
    h0 = spec["h0"]
    u_scale = 12.0 / spec["u_ref"]  # px per m of deflection
    x_min, x_max = -0.35 * length, 1.35 * length
    px_per_m = WIDTH / (x_max - x_min)

    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = _SKY
    ground = int(HEIGHT * 0.85)
    img[ground:] = _GROUND
    beam_top, beam_h = int(HEIGHT * 0.55), 10

    # Approach beams (rigid) and piers.
    sx0 = int(round((0.0 - x_min) * px_per_m))
    sx1 = int(round((length - x_min) * px_per_m))
    _fill(img, 0, sx0, beam_top, beam_top + beam_h, _BEAM)
    _fill(img, sx1, WIDTH, beam_top, beam_top + beam_h, _BEAM)
    # The abutments and, on a line of spans, the piers between them.
    spans = int(spec.get("spans", 1))
    for j in range(spans + 1):
        sx = int(round((j * length / spans - x_min) * px_per_m))
        _fill(img, sx - 4, sx + 4, beam_top + beam_h, ground, _PIER)

    # The deflected span: per pixel column, the top of the beam moves down by u.
    cols = np.arange(max(0, sx0), min(WIDTH, sx1 + 1))
    x_cols = x_min + (cols + 0.5) / px_per_m
    defl = np.interp(x_cols, xs, np.nan_to_num(u))
    tops = beam_top + np.clip(np.round(defl * u_scale), -40, 40).astype(int)
    rows = np.arange(HEIGHT)[:, None]
    mask = (rows >= tops[None, :]) & (rows < tops[None, :] + beam_h)
    span = img[:, cols]
    span[mask] = _BEAM
    img[:, cols] = span

    # Vehicles: a magnet under a car body, centred on the load point.
    spacing = float(np.min(np.diff(-pos))) if len(pos) > 1 else length
    car_len = max(4.0, min(0.8 * spacing, 0.5 * length))
    half = int(round(0.5 * car_len * px_per_m))
    for k in range(len(pos)):
        cx = int(round((pos[k] - x_min) * px_per_m))
        if cx + half < 0 or cx - half >= WIDTH:
            continue
        local = float(np.interp(pos[k], xs, np.nan_to_num(u))) if on[k] else 0.0
        surface = beam_top + int(np.clip(round(local * u_scale), -40, 40))
        g = float(gaps[k]) if np.isfinite(gaps[k]) else -1.0
        lost = not (0.0 < g < 2.0 * h0)
        gap_px = int(round(2 + 6 * np.clip(g / h0, 0.0, 2.0)))
        magnet_bottom = surface - gap_px
        _fill(img, cx - half, cx + half, magnet_bottom - 6, magnet_bottom, _MAGNET)
        colour = _CAR_LOST if lost else (_CAR if on[k] else _CAR_OFF)
        _fill(img, cx - half, cx + half, magnet_bottom - 40, magnet_bottom - 9, colour)
    return img
