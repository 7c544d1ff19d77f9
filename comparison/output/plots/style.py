"""What every figure shares: the Agg backend (files only), atomic PNG writing, colours.

Only the modules of :mod:`comparison.output.plots` import matplotlib, and they import it
through this module, so the backend is chosen once, before pyplot loads.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display on a build machine or in a worker

import matplotlib.pyplot as plt  # noqa: E402 - after the backend choice

from comparison.files import write_atomic  # noqa: E402

__all__ = ["BUNDLE_COLORS", "CLASS_COLORS", "DPI", "FIGURES_ENV", "OKABE_ITO", "figures_rendered",
           "placeholder", "plt", "save_figure", "tight_layout", "unrendered_png"]

DPI = 130
BUNDLE_COLORS = {"twin": "tab:blue", "triple": "tab:orange", "quad": "tab:green"}
OKABE_ITO = {"orange": "#E69F00", "sky blue": "#56B4E9", "bluish green": "#009E73",
             "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00",
             "reddish purple": "#CC79A7", "black": "#000000"}
"""The Okabe-Ito palette: eight colours told apart with every common colour-vision deficiency."""
CLASS_COLORS = {"accurate": OKABE_ITO["bluish green"], "inaccurate": OKABE_ITO["yellow"],
                "diverged": OKABE_ITO["vermillion"], "solver stopped": OKABE_ITO["blue"],
                "timeout": "#999999", "error": OKABE_ITO["black"]}
"""Colour of each run class of the stability map, by its value
(:class:`comparison.studies.stability.RunClass`), from :data:`OKABE_ITO`."""


FIGURES_ENV = "SPACER_XCHECK_FIGURES"
"""Environment variable: ``0`` (or ``off``, ``no``, ``false``) makes :func:`save_figure` write
:func:`unrendered_png` instead of rendering.  Rendering is most of a figure's cost; the test
suite sets it (tests/conftest.py) so that only the tests that read a figure pay for one, while
every other output, link and file name is still written and checked."""


def figures_rendered() -> bool:
    """Whether :func:`save_figure` renders (``SPACER_XCHECK_FIGURES`` not set to off)."""
    return os.environ.get(FIGURES_ENV, "1").strip().lower() not in ("0", "off", "no", "false")


def unrendered_png() -> bytes:
    """A valid 1 x 1 white PNG: what :func:`save_figure` writes when figures are off."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)   # 1 x 1, 8-bit greyscale
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\x00\xff")) + chunk(b"IEND", b""))


def tight_layout(fig, **kwargs) -> None:
    """``fig.tight_layout(**kwargs)``, skipped when figures are off: the layout measures every
    text with the renderer (most of an unrendered figure's cost) and only moves pixels."""
    if figures_rendered():
        fig.tight_layout(**kwargs)


def save_figure(fig, path: Path, *, tight: bool = True, dpi: int = DPI) -> None:
    """Write a PNG atomically (a kill mid-write leaves the old file) and close the figure.

    No "Software" metadata, so equal figures give equal bytes.  With :data:`FIGURES_ENV` off
    the figure is closed unrendered and :func:`unrendered_png` is written in its place.
    """
    if not figures_rendered():
        plt.close(fig)
        write_atomic(Path(path), unrendered_png())
        return
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight" if tight else None,
                metadata={"Software": None})
    plt.close(fig)
    write_atomic(Path(path), buffer.getvalue())


def placeholder(path: Path, text: str) -> None:
    """A small figure that says why there is nothing to draw (the report still links a file)."""
    fig, ax = plt.subplots(figsize=(6, 1.5))
    ax.axis("off")
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=11)
    save_figure(fig, path)
