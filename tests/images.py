"""Reading back the image files a test wrote: :func:`png_size`."""
from __future__ import annotations

from PIL import Image

__all__ = ["png_size"]


def png_size(path):
    """The (width, height) of the PNG file at ``path``; fails the test if it is not a PNG."""
    with Image.open(path) as img:
        assert img.format == "PNG"
        return img.size
