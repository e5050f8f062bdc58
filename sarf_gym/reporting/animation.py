"""An animation of the arm: several agents' runs of one scenario side by side, as a GIF.

Each frame is what ``env.render()`` returns in ``render_mode="rgb_array"`` at the recorded state (the
env's own :class:`~sarf_gym.envs.rendering.ArmRenderer`: the arm in blue, the reference pose as a grey ghost,
joint 3 on the gauge), with the run's label (a line of the caption per line of the label), the time and its
largest ``|e|`` written above. Needs the ``render`` extra (pygame, imageio).
"""

from __future__ import annotations

import io

import numpy as np

from sarf_gym._utils.optional import require
from sarf_gym.physics.plant import PAPER_PLANT

__all__ = ["arm_animation"]

#: pixels of a caption line and of the caption's margins
LINE_HEIGHT, CAPTION_MARGIN = 19, 6


def _stroke(trajectories) -> tuple[float, float]:
    """The q3 range the gauge shows, as the env shows it for these references."""
    q3 = np.concatenate([traj.q_des[:, 2] for traj in trajectories])
    return min(0.0, float(q3.min())), float(q3.max()) + 0.2


def _caption(pygame, font, frame: np.ndarray, lines, n_lines: int) -> np.ndarray:
    """``frame`` under a white caption of ``n_lines`` lines (the same height for every panel of a frame)."""
    surface = pygame.Surface((frame.shape[1], CAPTION_MARGIN + LINE_HEIGHT * n_lines))
    surface.fill((255, 255, 255))
    for i, text in enumerate(lines):
        surface.blit(font.render(text, True, (20, 20, 20)), (8, 4 + LINE_HEIGHT * i))
    head = np.transpose(np.asarray(pygame.surfarray.pixels3d(surface)), axes=(1, 0, 2))
    return np.concatenate([head, frame], axis=0)


def _resize(image: np.ndarray, size: int) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.fromarray(image).resize((size, size), Image.Resampling.LANCZOS))


def arm_animation(trajectories: dict, fps: int = 20, size: int = 340) -> bytes:
    """A looping GIF of ``trajectories = {label: Trajectory}`` side by side, at ``fps`` frames per
    simulated second (the runs must share their time grid); a label may hold several lines."""
    from sarf_gym.envs.rendering import ArmRenderer

    pygame = require("pygame", "render", "The arm animation")
    imageio = require("imageio.v3", "render", "The arm animation")
    pygame.font.init()
    font = pygame.font.Font(None, 22)  # pygame's bundled font: the same pixels on every machine
    renderer = ArmRenderer(PAPER_PLANT, "rgb_array", fps, _stroke(trajectories.values()))
    first = next(iter(trajectories.values()))
    every = max(int(round(1.0 / (fps * first.dt))), 1)
    n_lines = 1 + max(label.count("\n") + 1 for label in trajectories)
    frames = []
    for k in range(0, len(first.t), every):
        panels = []
        for label, traj in trajectories.items():
            image = _resize(renderer.draw(traj.q[k], traj.q_des[k]), size)
            error = float(np.max(np.abs(traj.q[k] - traj.q_des[k])))
            lines = (*label.split("\n"), f"t = {traj.t[k]:.2f} s   max |e| = {error:.1e}")
            panel = _caption(pygame, font, image, lines, n_lines)
            panel[:, -2:] = 160  # a grey rule between the panels
            panels.append(panel)
        frames.append(np.concatenate(panels, axis=1))
    renderer.close()
    buf = io.BytesIO()
    imageio.imwrite(buf, np.stack(frames), extension=".gif", duration=1000 / fps, loop=0)
    return buf.getvalue()
