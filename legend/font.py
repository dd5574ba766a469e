"""The legend's text: Blender's own UI font (Inter) drawn by `blf` into an image buffer, so that
any UTF-8 text a field name carries draws (brackets, units, °, µ, ², lower case), in background
renders too: `blf.bind_imbuf` draws on the CPU, no GPU context needed (Blender 4.3 and later).
Where blf cannot draw into a buffer (Blender 4.2; outside Blender, where the layout's tests
run), a 5x7 bitmap font of capitals, digits and the signs of numbers and units; lower case
draws as capitals, a character it lacks as "?".

A font has `line_units`, the height of a line of text in units (font pixels at scale 1), and
draws `mask(text, scale)`: (line_units * scale, w) float32 coverage from 0 to 1, rows top to
bottom, w about `width(text) * scale` (`width` in units, a float).
"""

import atexit
import functools
import math
import os
import shutil
import struct
import tempfile

import numpy as np

_GLYPH_ROWS = {
    " ": "..... ..... ..... ..... ..... ..... .....",
    "0": ".###. #...# #..## #.#.# ##..# #...# .###.",
    "1": "..#.. .##.. ..#.. ..#.. ..#.. ..#.. .###.",
    "2": ".###. #...# ....# ...#. ..#.. .#... #####",
    "3": "##### ...#. ..#.. ...#. ....# #...# .###.",
    "4": "...#. ..##. .#.#. #..#. ##### ...#. ...#.",
    "5": "##### #.... ####. ....# ....# #...# .###.",
    "6": "..##. .#... #.... ####. #...# #...# .###.",
    "7": "##### ....# ...#. ..#.. .#... .#... .#...",
    "8": ".###. #...# #...# .###. #...# #...# .###.",
    "9": ".###. #...# #...# .#### ....# ...#. .##..",
    "A": ".###. #...# #...# ##### #...# #...# #...#",
    "B": "####. #...# #...# ####. #...# #...# ####.",
    "C": ".###. #...# #.... #.... #.... #...# .###.",
    "D": "###.. #..#. #...# #...# #...# #..#. ###..",
    "E": "##### #.... #.... ####. #.... #.... #####",
    "F": "##### #.... #.... ####. #.... #.... #....",
    "G": ".###. #...# #.... #.### #...# #...# .####",
    "H": "#...# #...# #...# ##### #...# #...# #...#",
    "I": ".###. ..#.. ..#.. ..#.. ..#.. ..#.. .###.",
    "J": "..### ...#. ...#. ...#. ...#. #..#. .##..",
    "K": "#...# #..#. #.#.. ##... #.#.. #..#. #...#",
    "L": "#.... #.... #.... #.... #.... #.... #####",
    "M": "#...# ##.## #.#.# #.#.# #...# #...# #...#",
    "N": "#...# #...# ##..# #.#.# #..## #...# #...#",
    "O": ".###. #...# #...# #...# #...# #...# .###.",
    "P": "####. #...# #...# ####. #.... #.... #....",
    "Q": ".###. #...# #...# #...# #.#.# #..#. .##.#",
    "R": "####. #...# #...# ####. #.#.. #..#. #...#",
    "S": ".#### #.... #.... .###. ....# ....# ####.",
    "T": "##### ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    "U": "#...# #...# #...# #...# #...# #...# .###.",
    "V": "#...# #...# #...# #...# #...# .#.#. ..#..",
    "W": "#...# #...# #...# #.#.# #.#.# #.#.# .#.#.",
    "X": "#...# #...# .#.#. ..#.. .#.#. #...# #...#",
    "Y": "#...# #...# .#.#. ..#.. ..#.. ..#.. ..#..",
    "Z": "##### ....# ...#. ..#.. .#... #.... #####",
    ".": "..... ..... ..... ..... ..... .##.. .##..",
    "-": "..... ..... ..... ##### ..... ..... .....",
    "+": "..... ..#.. ..#.. ##### ..#.. ..#.. .....",
    "_": "..... ..... ..... ..... ..... ..... #####",
    "(": "...#. ..#.. .#... .#... .#... ..#.. ...#.",
    ")": ".#... ..#.. ...#. ...#. ...#. ..#.. .#...",
    "/": "..... ....# ...#. ..#.. .#... #.... .....",
    ":": "..... .##.. .##.. ..... .##.. .##.. .....",
    "[": ".###. .#... .#... .#... .#... .#... .###.",
    "]": ".###. ...#. ...#. ...#. ...#. ...#. .###.",
    "|": "..#.. ..#.. ..#.. ..#.. ..#.. ..#.. ..#..",
    ",": "..... ..... ..... ..... .##.. ..#.. .#...",
    "=": "..... ..... ##### ..... ##### ..... .....",
    "%": "##... ##..# ...#. ..#.. .#... #..## ...##",
    "*": "..... #.#.# .###. ##### .###. #.#.# .....",
    "'": "..#.. ..#.. ..... ..... ..... ..... .....",
    "°": ".##.. #..#. #..#. .##.. ..... ..... .....",
    "µ": "..... #...# #...# #...# #..## ###.# #....",
    "²": ".##.. #..#. ..#.. .#... ####. ..... .....",
    "³": "###.. ...#. .##.. ...#. ###.. ..... .....",
    "?": ".###. #...# ....# ...#. ..#.. ..... ..#..",
    "×": "..... #...# .#.#. ..#.. .#.#. #...# .....",
    # Superscripts (a scalar bar's powers of ten, 10⁻²⁰; ² and ³ are the units' above): small digits at the capitals' top.
    "⁰": ".###. .#.#. .#.#. .#.#. .###. ..... .....",
    "¹": "..#.. .##.. ..#.. ..#.. .###. ..... .....",
    "⁴": ".#.#. .#.#. .###. ...#. ...#. ..... .....",
    "⁵": ".###. .#... .###. ...#. .###. ..... .....",
    "⁶": ".###. .#... .###. .#.#. .###. ..... .....",
    "⁷": ".###. ...#. ...#. ...#. ...#. ..... .....",
    "⁸": ".###. .#.#. .###. .#.#. .###. ..... .....",
    "⁹": ".###. .#.#. .###. ...#. .###. ..... .....",
    "⁻": "..... ..... .###. ..... ..... ..... .....",
}
GLYPHS = {
    char: np.array([[c == "#" for c in row] for row in rows.split()], dtype=bool) for char, rows in _GLYPH_ROWS.items()
}
GLYPH_WIDTH, GLYPH_HEIGHT = 5, 7
ADVANCE = GLYPH_WIDTH + 1  # one blank column between characters


class BitmapFont:
    line_units = GLYPH_HEIGHT

    def width(self, text):
        return max(0, len(text) * ADVANCE - 1)

    def mask(self, text, scale=1):
        mask = np.zeros((GLYPH_HEIGHT, self.width(text)), dtype=bool)
        for i, char in enumerate(text):
            glyph = GLYPHS.get(char, GLYPHS.get(char.upper(), GLYPHS["?"]))
            mask[:, i * ADVANCE : i * ADVANCE + GLYPH_WIDTH] = glyph
        return np.kron(mask, np.ones((scale, scale), dtype=bool)).astype(np.float32)


def _write_blank_bmp(path, width, height):
    """An all-black 24-bit BMP: loaded as the ImBuf blf draws into, it makes imbuf.write write
    an uncompressed BMP back (a new ImBuf writes only PNG, and imbuf has no pixel access)."""
    row = (3 * width + 3) & ~3  # rows padded to 4 bytes
    header = b"BM" + struct.pack("<IHHI", 54 + row * height, 0, 0, 54)
    header += struct.pack("<IiiHHIIiiII", 40, width, height, 1, 24, 0, row * height, 2835, 2835, 0, 0)
    with open(path, "wb") as file:
        file.write(header + bytes(row * height))


def _read_bmp_grey(path):
    """(h, w) float32 of a 24-bit BMP's green channel over 255, rows top to bottom."""
    with open(path, "rb") as file:
        data = file.read()
    (offset,) = struct.unpack("<I", data[10:14])
    width, height = struct.unpack("<ii", data[18:26])
    row = (3 * width + 3) & ~3
    pixels = np.frombuffer(data, np.uint8, row * abs(height), offset).reshape(abs(height), row)
    grey = pixels[:, : 3 * width].reshape(abs(height), width, 3)[..., 1].astype(np.float32) / 255.0
    return grey[::-1] if height > 0 else grey  # a positive height stores the bottom row first


class BlenderFont:
    """Inter, Blender's UI font, at 9 units to the em: capitals 6.6 units tall, accents up to 9,
    descenders 2.2 below the baseline, which lies 2.5 units above a line's bottom."""

    line_units = 12
    em_units = 9
    descent_units = 2.5
    _reference_scale = 8  # widths are measured at 8 pixels a unit, then given in units

    def __init__(self, blf, imbuf):
        self._blf, self._imbuf = blf, imbuf
        self._folder = None
        self._copy = None  # our copy of Blender's UI font file ("" where it has none)

    def _font_id(self):
        """A font id of our own: blf.load of the file Blender already loaded returns Blender's
        UI font id, whose size, colour and buffer the interface's drawing (in another thread
        during F12) would share, so a copy of the file is loaded under another name. Loaded
        at every use: Blender drops the fonts scripts loaded when it opens a file (a kept
        id is then unknown to blf), and blf.load of a file it holds returns its id."""
        if self._copy is None:
            import bpy

            self._folder = tempfile.mkdtemp(prefix="cellcast-legend-")
            atexit.register(shutil.rmtree, self._folder, ignore_errors=True)
            fonts = bpy.utils.system_resource("DATAFILES", path="fonts")
            source = os.path.join(fonts, "Inter.woff2") if fonts else ""
            self._copy = ""
            if os.path.isfile(source):
                self._copy = os.path.join(self._folder, "cellcast-legend-Inter.woff2")
                shutil.copyfile(source, self._copy)
        font = self._blf.load(self._copy) if self._copy else -1
        return font if font >= 0 else 0  # 0: the UI font itself, if Inter is not found

    def width(self, text):
        font = self._font_id()
        self._blf.size(font, self.em_units * self._reference_scale)
        return self._blf.dimensions(font, text)[0] / self._reference_scale

    @functools.lru_cache(maxsize=512)
    def mask(self, text, scale=1):
        blf, font = self._blf, self._font_id()
        blf.size(font, self.em_units * scale)
        width = max(1, math.ceil(blf.dimensions(font, text)[0]) + scale)
        height = self.line_units * scale
        path = os.path.join(self._folder, "text.bmp")
        _write_blank_bmp(path, width, height)
        image = self._imbuf.load(path)
        with blf.bind_imbuf(font, image):
            blf.color(font, 1.0, 1.0, 1.0, 1.0)
            blf.position(font, 0.0, self.descent_units * scale, 0.0)
            blf.draw_buffer(font, text)
        image.filepath = path
        self._imbuf.write(image)
        image.free()
        return _read_bmp_grey(path)


def _font():
    """The Blender font where blf draws into image buffers, else the bitmap font."""
    try:
        import blf
        import imbuf
    except ImportError:
        return BitmapFont()
    return BlenderFont(blf, imbuf) if hasattr(blf, "bind_imbuf") else BitmapFont()


FONT = _font()
