"""``render_mode="human"``: a pygame window showing `swarmzoo.envs.render.render_frame`.

As PettingZoo's MPE does: the window opens on the first frame, each ``show`` draws one frame,
pumps the window's events (so it stays responsive) and waits to hold ``fps``; ``close`` shuts
the display. pygame is optional (``pip install 'swarmzoo[human]'``, which installs pygame-ce,
the build MPE2 uses; both provide the ``pygame`` module). Headless machines: set
``SDL_VIDEODRIVER=dummy`` (or run under Xvfb).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _pygame() -> Any:
    try:
        import pygame
    except ImportError as e:
        raise ImportError(
            "render_mode='human' needs pygame; install it with: pip install 'swarmzoo[human]'"
        ) from e
    return pygame


class RenderWindow:
    """A window that shows RGB frames (``(H, W, 3)`` uint8) at up to ``fps`` frames/s."""

    def __init__(self, fps: float = 10.0, title: str = "swarmzoo uav_swarm_v2") -> None:
        if not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and fps > 0):
            raise ValueError(f"fps: must be a positive number, got {fps!r}")
        self.fps = float(fps)
        self.title = title
        self._pg = _pygame()
        self._screen = None
        self._clock = None
        self.frames_shown = 0

    @property
    def is_open(self) -> bool:
        return self._screen is not None

    def show(self, frame: np.ndarray) -> None:
        """Draw ``frame`` into the window (opening or resizing it to the frame's size)."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(
                f"frame: expected an (H, W, 3) uint8 image, got shape "
                f"{frame.shape} dtype {frame.dtype}"
            )
        pg = self._pg
        h, w = frame.shape[:2]
        if self._screen is None or self._screen.get_size() != (w, h):
            if self._screen is None:
                pg.display.init()
                pg.display.set_caption(self.title)
                self._clock = pg.time.Clock()
            self._screen = pg.display.set_mode((w, h))
        surf = pg.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self._screen.blit(surf, (0, 0))
        pg.event.pump()
        pg.display.flip()
        self._clock.tick(self.fps)
        self.frames_shown += 1

    def pixels(self) -> np.ndarray:
        """What the window shows now, ``(H, W, 3)`` uint8 (for tests)."""
        if self._screen is None:
            raise RuntimeError("the window is not open (no frame shown yet)")
        return self._pg.surfarray.array3d(self._screen).swapaxes(0, 1).copy()

    def close(self) -> None:
        if self._screen is not None:
            self._pg.display.quit()
            self._screen = None
