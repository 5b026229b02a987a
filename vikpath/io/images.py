"""Opening an image file: the size rule, and Pillow's errors as one line.

Every image vikpath reads (a map, a ROS map's picture) is opened here.
Pillow refuses images above 179 million pixels as possible "decompression
bombs" and warns above 89 million. vikpath's rule instead: an image of up to
:data:`MAX_IMAGE_PIXELS` (1,073,741,824 = 32768 x 32768) is read (its grey
levels take one byte a pixel; whether the map can then be planned on is
the memory check's question, :mod:`vikpath.core.memory`); a larger one is
refused, from its header, before any pixel is decoded.
"""

from __future__ import annotations

import threading
import warnings
from contextlib import contextmanager

from ..core.errors import InputError, one_line

#: The most pixels an image may have (read from its header first).
MAX_IMAGE_PIXELS = 1 << 30

_limit_lock = threading.Lock()  # Pillow's limit is one module global


@contextmanager
def open_image(source, name: str):
    """The Pillow image of ``source`` (a path or a binary file), loaded, or an
    :class:`InputError` naming ``name``: not an image, damaged, truncated,
    or larger than :data:`MAX_IMAGE_PIXELS`."""
    from PIL import Image

    try:
        with _limit_lock, warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            saved, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, MAX_IMAGE_PIXELS
            try:
                image = Image.open(source)
            finally:
                Image.MAX_IMAGE_PIXELS = saved
        with image:
            width, height = image.size
            if width * height > MAX_IMAGE_PIXELS:
                raise InputError(f"{name}: the image is {width}x{height} pixels, more than vikpath reads "
                                 f"({MAX_IMAGE_PIXELS:,})")
            if width * height == 0:
                raise InputError(f"{name}: the image is empty ({width}x{height} pixels)")
            image.load()
            yield image
    except InputError:
        raise
    except Image.DecompressionBombError:
        raise InputError(f"{name}: the image has more than {2 * MAX_IMAGE_PIXELS:,} pixels") from None
    except (OSError, ValueError, SyntaxError, EOFError, MemoryError) as error:
        # UnidentifiedImageError is an OSError; truncated data and bad headers
        # raise OSError, ValueError or SyntaxError depending on the format
        raise InputError(f"cannot read {name} as an image: {one_line(error)}") from None
