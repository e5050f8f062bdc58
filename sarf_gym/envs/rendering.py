"""Top-view drawing of the SCARA arm with pygame (the library Gymnasium's classic-control envs use).

Links 1 and 2 are drawn from above, the reference pose as a faint ghost; the prismatic joint 3 is a
vertical gauge on the right (q3 grows downwards, as the joint does). Works headless for ``rgb_array``.
"""

from __future__ import annotations

import os

import numpy as np

from sarf_gym.physics.plant import ScaraPlant

SIZE = 500
GAUGE_WIDTH = 60


def _import_pygame():
    try:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("rendering needs pygame: pip install 'sarf-gym[render]' (or pip install pygame)") from exc
    return pygame


class ArmRenderer:
    """Draws frames; ``human`` mode opens a window, ``rgb_array`` returns ``(500, 500, 3)`` uint8 arrays."""

    def __init__(self, plant: ScaraPlant, render_mode: str, fps: int, stroke: tuple[float, float]):
        self.pygame = _import_pygame()
        self.plant = plant
        self.render_mode = render_mode
        self.fps = fps
        self.stroke = stroke  # (min, max) of q3 shown on the gauge, m
        self.window = None
        self.clock = None
        self.scale = (SIZE - GAUGE_WIDTH) / 2.0 / (plant.l1 + plant.l2) * 0.9

    def _to_px(self, xy) -> tuple[int, int]:
        cx = (SIZE - GAUGE_WIDTH) / 2.0
        return int(round(cx + self.scale * xy[0])), int(round(SIZE / 2.0 - self.scale * xy[1]))

    def draw(self, q, q_des) -> np.ndarray | None:
        pg = self.pygame
        surface = pg.Surface((SIZE, SIZE))
        surface.fill((255, 255, 255))
        base = self._to_px((0.0, 0.0))
        for pose, colour, width in ((q_des, (200, 200, 200), 6), (q, (40, 90, 160), 10)):
            elbow, tip = self.plant.joint_positions(pose)
            points = [base, self._to_px(elbow), self._to_px(tip)]
            pg.draw.lines(surface, colour, False, points, width)
            for p in points:
                pg.draw.circle(surface, (30, 30, 30), p, width // 2 + 2)
        # joint-3 gauge: a bar whose length is q3 within the stroke
        lo, hi = self.stroke
        top, bottom = 40, SIZE - 40
        x = SIZE - GAUGE_WIDTH // 2

        def level(v):
            frac = min(max((v - lo) / (hi - lo), 0.0), 1.0)
            return int(round(top + frac * (bottom - top)))

        pg.draw.line(surface, (180, 180, 180), (x, top), (x, bottom), 2)
        pg.draw.line(surface, (200, 200, 200), (x - 18, level(q_des[2])), (x + 18, level(q_des[2])), 4)
        pg.draw.rect(surface, (40, 90, 160), pg.Rect(x - 8, top, 16, max(level(q[2]) - top, 1)))

        if self.render_mode == "human":
            if self.window is None:
                pg.display.init()
                self.window = pg.display.set_mode((SIZE, SIZE))
                pg.display.set_caption("ScaraRRP-v0")
                self.clock = pg.time.Clock()
            self.window.blit(surface, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.asarray(pg.surfarray.pixels3d(surface)), axes=(1, 0, 2)).copy()

    def close(self) -> None:
        if self.window is not None:
            self.pygame.display.quit()
            self.window = None
