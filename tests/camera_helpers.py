"""Shared helpers of the camera tests (not a test module)."""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from sim.scenario import load_scenario


def scenario_with(*overrides: str, width: int = 640, height: int = 480):
    """A default scenario with ``--set`` style overrides and the given image size."""
    return load_scenario(None, overrides=(f"camera.width={width}", f"camera.height={height}", *overrides))


def rim_points_runway(marker, *, n: int = 720) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    r = marker.diameter_m / 2.0
    c = marker.p_runway_m
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.zeros(n)])


def polygon_centroid(uv: np.ndarray) -> np.ndarray:
    """Area centroid of a closed polygon (the exact centroid of a projected disc, sampled finely)."""
    x, y = uv[:, 0], uv[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cross = x * y1 - x1 * y
    area = cross.sum() / 2.0
    return np.array([((x + x1) * cross).sum() / (6.0 * area), ((y + y1) * cross).sum() / (6.0 * area)])


def paint_share(image_rgb: np.ndarray, background_rgb: np.ndarray, *, paint_rgb) -> np.ndarray:
    """Per-pixel share of marker paint (0..1), from the render with and without the markers.

    With ``background`` the same view rendered with the markers hidden, an
    anti-aliased pixel is ``share * paint + (1 - share) * background``; solve
    for the share by least squares.  Exact whatever the asphalt texture.
    """
    c = np.asarray(image_rgb, np.float64) / 255.0
    b = np.asarray(background_rgb, np.float64) / 255.0
    axis = np.asarray(paint_rgb, float) - b
    denom = np.maximum((axis * axis).sum(axis=-1), 1e-6)
    return np.clip(((c - b) * axis).sum(axis=-1) / denom, 0.0, 1.0)


def blob_centroid(image_rgb: np.ndarray, background_rgb: np.ndarray, *, rim_uv: np.ndarray,
                  paint_rgb) -> tuple[np.ndarray, float]:
    """Paint-weighted centroid near a projected rim (pixel i spans [i, i+1)), and the total paint in pixels."""
    h, w = image_rgb.shape[:2]
    region = np.zeros((h, w), np.uint8)
    cv2.fillPoly(region, [np.round(rim_uv * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    region = cv2.dilate(region, np.ones((5, 5), np.uint8))
    wt = paint_share(image_rgb, background_rgb, paint_rgb=paint_rgb) * region
    total = wt.sum()
    jj, ii = np.mgrid[0:h, 0:w]
    return np.array([(wt * (ii + 0.5)).sum() / total, (wt * (jj + 0.5)).sum() / total]), float(total)


def laplacian_energy(image_rgb: np.ndarray) -> float:
    g = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY).astype(np.float32)
    return float(np.mean(cv2.Laplacian(g, cv2.CV_32F) ** 2))


def with_camera(scenario, **changes):
    return dataclasses.replace(scenario, camera=dataclasses.replace(scenario.camera, **changes))
