"""The contact sheet: the plate, the composite, every AOV and the difference to the plate, in a
grid, each tile with its name under it (OpenImageIO's text rendering, its built-in font)."""

from __future__ import annotations

import numpy as np


def _tile(img: np.ndarray, width: int) -> np.ndarray:
    a = np.asarray(img, np.float32)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, -1)
    a = a[..., :3]
    h, w = a.shape[:2]
    step = max(1, int(np.ceil(w / width)))
    if step > 1:  # box-filter down by an integer factor
        hh, ww = (h // step) * step, (w // step) * step
        a = a[:hh, :ww].reshape(hh // step, step, ww // step, step, 3).mean(axis=(1, 3))
    return np.nan_to_num(a, nan=0.0, posinf=1.0, neginf=0.0)


#: Height of the label strip under each tile, px.
LABEL_HEIGHT = 18


def _label(text: str, width: int) -> np.ndarray:
    """(LABEL_HEIGHT, width, 3) light text on the sheet's grey; blank if text cannot be drawn."""
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(oiio.ImageSpec(width, LABEL_HEIGHT, 3, oiio.FLOAT))
    oiio.ImageBufAlgo.fill(buf, (0.18, 0.18, 0.18))
    oiio.ImageBufAlgo.render_text(buf, 3, LABEL_HEIGHT - 5, text, 13, "", (0.92, 0.92, 0.92))
    oiio.geterror()  # a missing font leaves the strip blank rather than failing the report
    return np.asarray(buf.get_pixels(oiio.FLOAT), np.float32).reshape(LABEL_HEIGHT, width, 3)


def contact_sheet(tiles: list[tuple[str, np.ndarray]], *, columns: int = 4, width: int = 256,
                  gap: int = 4, labels: bool = True) -> np.ndarray:
    """Tiles (name, image in [0, 1]) in a grid, ``columns`` wide, each at most ``width`` px,
    with its name under it (``labels``)."""
    imgs = [_tile(img, width) for _, img in tiles]
    th = max(i.shape[0] for i in imgs)
    tw = max(i.shape[1] for i in imgs)
    lh = LABEL_HEIGHT if labels else 0
    rows = (len(imgs) + columns - 1) // columns
    sheet = np.full((rows * (th + lh + gap) + gap, columns * (tw + gap) + gap, 3), 0.18, np.float32)
    for k, im in enumerate(imgs):
        r, c = divmod(k, columns)
        y, x = gap + r * (th + lh + gap), gap + c * (tw + gap)
        sheet[y:y + im.shape[0], x:x + im.shape[1]] = im
        if labels:
            sheet[y + th:y + th + lh, x:x + tw] = _label(tiles[k][0], tw)
    return sheet
