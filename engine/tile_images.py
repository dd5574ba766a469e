"""The rows of the image files farm tiles are written to (engine/tiles.py), as stored: a
scanline OpenEXR file (one part, as Blender 4.x writes a multilayer EXR, or one part per
pass, as 5.x does) or a PNG, and one file written from several of them, each row taken from
the file the caller names. Every header is kept as the first file has it (compression,
channel types, data window, layer and part names, metadata): only the pixel data is put
together, byte for byte, so the result holds the very values of its sources whatever the
channels' types. Standard library and numpy only: it runs in every Blender, distributions'
builds included (Debian's has no OpenImageIO).

EXR: every block (the scanlines compressed together: 1, 16, 32 or 256 by codec) is copied as
stored, so every codec OpenEXR writes scanline files with goes through unchanged, lossy ones
included; its rows must all come from one file (tiles.tile_rows splits frames so). PNG: every
row is unfiltered and written again (the Up filter).
"""

import dataclasses
import math
import struct
import zlib

import numpy as np


class ImageFileError(Exception):
    """A file that cannot be read or put together here, and why (the message names it)."""


EXR_MAGIC = b"\x76\x2f\x31\x01"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# OpenEXR's version field flags, and its compression codes -> scanlines per block.
EXR_TILED, EXR_DEEP, EXR_MULTIPART = 0x200, 0x800, 0x1000
EXR_LINES_PER_BLOCK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256, 10: 256, 11: 32}
EXR_CODECS = {
    **{0: "NONE", 1: "RLE", 2: "ZIPS", 3: "ZIP", 4: "PIZ", 5: "PXR24", 6: "B44", 7: "B44A", 8: "DWAA", 9: "DWAB"},
    **{10: "HTJ2K256", 11: "HTJ2K32"},
}
PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}  # by colour type


def read(path):
    """The stored image of `path` (ExrImage or PngImage, by the file's signature)."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as error:
        raise ImageFileError(f"{path}: cannot read it ({error.strerror})") from None
    if data.startswith(EXR_MAGIC):
        return ExrImage.parse(path, data)
    if data.startswith(PNG_SIGNATURE):
        return PngImage.parse(path, data)
    raise ImageFileError(f"{path}: neither an OpenEXR file nor a PNG")


def write_rows(output, images, row_source):
    """Writes `output` as images[0] with each row y (from the top) of every part taken from
    images[row_source[y]] (`images` a list, or a dict by tile); the images share one layout
    (their .layout are equal)."""
    data = type(images[0]).spliced(images, np.asarray(row_source))  # first: nothing written on an error
    with open(output, "wb") as f:
        f.write(data)


def _truncated(path):
    return ImageFileError(f"{path}: the file ends early (truncated or not an image)")


@dataclasses.dataclass
class ExrPart:
    header: bytes  # the part's attributes as stored, with their closing null byte
    layout: tuple  # (name, channels, data window, compression): what tiles of one image share
    ymin: int
    height: int
    lines: int  # scanlines per block
    chunks: list  # each block's stored data, by block from the top


@dataclasses.dataclass
class ExrImage:
    path: str
    version: bytes
    parts: list

    @property
    def layout(self):
        return [part.layout for part in self.parts]

    @property
    def height(self):
        return self.parts[0].height

    @property
    def block(self):
        """The rows of its blocks: where parts differ (a codec per part), the largest, which
        each part's divides (1, 16, 32 and 256)."""
        return max(part.lines for part in self.parts)

    @classmethod
    def parse(cls, path, data):
        try:
            return cls._parse(path, data)
        except (struct.error, IndexError, ValueError):
            raise _truncated(path) from None

    @classmethod
    def _parse(cls, path, data):
        (version,) = struct.unpack_from("<I", data, 4)
        if version & (EXR_TILED | EXR_DEEP):
            raise ImageFileError(f"{path}: a tiled or deep OpenEXR file (tiles are assembled from scanline images)")
        multipart = bool(version & EXR_MULTIPART)
        pos, headers = 8, []
        while True:
            start, attributes = pos, {}
            while data[pos] != 0:
                name, pos = _cstring(data, pos)
                kind, pos = _cstring(data, pos)
                (size,) = struct.unpack_from("<i", data, pos)
                attributes[name] = (kind, data[pos + 4 : pos + 4 + size])
                pos += 4 + size
            pos += 1
            headers.append((data[start:pos], attributes))
            if not multipart or data[pos] == 0:
                break
        pos += multipart  # the null byte closing the list of headers
        parts = [_exr_part(path, header, attributes) for header, attributes in headers]
        if len({part.height for part in parts}) > 1:
            raise ImageFileError(f"{path}: parts of different heights (tiles are bands of one image's rows)")
        offsets = []
        for part in parts:
            offsets.append(np.frombuffer(data, "<u8", len(part.chunks), pos))
            pos += 8 * len(part.chunks)
        for index, table in enumerate(offsets):
            for offset in table.tolist():
                if multipart:  # each chunk names its part
                    (index,) = struct.unpack_from("<i", data, offset)
                    offset += 4
                y, size = struct.unpack_from("<ii", data, offset)
                part = parts[index]
                block = (y - part.ymin) // part.lines
                if not 0 <= block < len(part.chunks) or offset + 8 + size > len(data):
                    raise _truncated(path)
                part.chunks[block] = data[offset + 8 : offset + 8 + size]
        if any(chunk is None for part in parts for chunk in part.chunks):
            raise _truncated(path)
        return cls(path, data[4:8], parts)

    @staticmethod
    def spliced(images, row_source):
        first = images[0]
        multipart = bool(struct.unpack("<I", first.version)[0] & EXR_MULTIPART)
        headers = b"".join(part.header for part in first.parts) + (b"\0" if multipart else b"")
        blocks = []
        for number, part in enumerate(first.parts):
            for block in range(len(part.chunks)):
                top = block * part.lines
                sources = row_source[top : min(top + part.lines, part.height)]
                if not (sources == sources[0]).all():
                    raise ImageFileError(
                        f"{first.path}: the block of rows {top} to {top + len(sources)} of part {part.layout[0]!r} "
                        f"({EXR_CODECS[part.layout[3]]}) would take rows of several tiles"
                    )
                chunk = images[sources[0]].parts[number].chunks[block]
                prefix = struct.pack("<i", number) if multipart else b""
                blocks.append(prefix + struct.pack("<ii", part.ymin + top, len(chunk)) + chunk)
        offset = 8 + len(headers) + 8 * len(blocks)
        table = []
        for block in blocks:
            table.append(offset)
            offset += len(block)
        return EXR_MAGIC + first.version + headers + struct.pack(f"<{len(table)}Q", *table) + b"".join(blocks)


def _exr_part(path, header, attributes):
    def value(name, fmt):
        if name not in attributes:
            raise ImageFileError(f"{path}: the OpenEXR header has no {name!r}")
        return struct.unpack_from(fmt, attributes[name][1])

    if attributes.get("type", ("", b"scanlineimage\0"))[1].rstrip(b"\0") != b"scanlineimage":
        raise ImageFileError(f"{path}: a tiled or deep OpenEXR part (tiles are assembled from scanline images)")
    xmin, ymin, xmax, ymax = value("dataWindow", "<4i")
    (compression,) = value("compression", "<B")
    if "channels" not in attributes:
        raise ImageFileError(f"{path}: the OpenEXR header has no 'channels'")
    channels = _exr_channels(attributes["channels"][1])
    height = ymax - ymin + 1
    lines = EXR_LINES_PER_BLOCK.get(compression)
    if lines is None:
        raise ImageFileError(f"{path}: an OpenEXR compression unknown here (code {compression})")
    name = attributes.get("name", ("", b""))[1].rstrip(b"\0").decode(errors="replace")
    return ExrPart(
        header=header,
        layout=(name, channels, (xmin, ymin, xmax, ymax), compression),
        ymin=ymin,
        height=height,
        lines=lines,
        chunks=[None] * math.ceil(height / lines),
    )


def _exr_channels(data):
    """((name, pixel type, x sampling, y sampling), ...) of a `chlist` attribute."""
    channels, pos = [], 0
    while data[pos] != 0:
        name, pos = _cstring(data, pos)
        kind, _linear, x_sampling, y_sampling = struct.unpack_from("<iB3xii", data, pos)
        pos += 16
        channels.append((name, kind, x_sampling, y_sampling))
    return tuple(channels)


def _cstring(data, pos):
    end = data.index(b"\0", pos)
    return data[pos:end].decode(errors="replace"), end + 1


@dataclasses.dataclass
class PngImage:
    path: str
    chunks: list  # (type, data) as stored, IDAT left out
    idat_at: int  # where the image data stood among them
    layout: tuple  # the chunks giving the rows' bytes their meaning: what tiles of one image share
    rows: np.ndarray  # (height, row bytes) uint8, unfiltered
    block = 1  # rows are written one by one (filtered again)

    @property
    def height(self):
        return len(self.rows)

    @classmethod
    def parse(cls, path, data):
        chunks, idat, pos, idat_at = [], [], len(PNG_SIGNATURE), None
        while pos < len(data):
            if pos + 8 > len(data):
                raise _truncated(path)
            size, kind = struct.unpack_from(">I4s", data, pos)
            body = data[pos + 8 : pos + 8 + size]
            pos += 12 + size
            if kind == b"IDAT":
                idat_at = len(chunks) if idat_at is None else idat_at
                idat.append(body)
            else:
                chunks.append((kind, body))
        if not chunks or chunks[0][0] != b"IHDR" or idat_at is None:
            raise _truncated(path)
        ihdr = chunks[0][1]
        width, height, depth, colour, _compression, _filter, interlace = struct.unpack(">IIBBBBB", ihdr)
        if interlace or colour not in PNG_CHANNELS:
            raise ImageFileError(f"{path}: an interlaced PNG or one of an unknown colour type")
        channels = PNG_CHANNELS[colour]
        try:
            lines = zlib.decompress(b"".join(idat))
        except zlib.error:
            raise _truncated(path) from None
        row_bytes = math.ceil(width * channels * depth / 8)
        if len(lines) != height * (row_bytes + 1):
            raise _truncated(path)
        rows = _unfilter(path, lines, height, row_bytes, max(1, channels * depth // 8))
        # What the bytes of a row mean: the header, and a palette's colours and alpha if any.
        meaning = tuple((kind, body) for kind, body in chunks if kind in (b"IHDR", b"PLTE", b"tRNS"))
        return cls(path, chunks, idat_at, meaning, rows)

    @staticmethod
    def spliced(images, row_source):
        first = images[0]
        rows = np.stack([images[k].rows[y] for y, k in enumerate(row_source.tolist())])
        # Each row as its difference from the row above (PNG's Up filter: 2).
        up = np.diff(rows, axis=0, prepend=np.zeros_like(rows[:1]))
        filtered = np.concatenate([np.full((len(rows), 1), 2, np.uint8), up], axis=1)
        chunks = list(first.chunks)
        chunks.insert(first.idat_at, (b"IDAT", zlib.compress(filtered.tobytes(), 6)))
        out = [PNG_SIGNATURE]
        for kind, body in chunks:
            out.append(struct.pack(">I4s", len(body), kind) + body + struct.pack(">I", zlib.crc32(kind + body)))
        return b"".join(out)


def _unfilter(path, lines, height, row_bytes, bpp):
    """PNG's rows with their filters undone (None, Sub, Up at once; Average and Paeth, whose
    every byte depends on the one before, byte by byte)."""
    lines = np.frombuffer(lines, np.uint8).reshape(height, row_bytes + 1)
    rows = np.empty((height, row_bytes), np.uint8)
    prior = np.zeros(row_bytes, np.uint8)
    for y in range(height):
        kind, line = int(lines[y, 0]), lines[y, 1:]
        if kind == 0:
            rows[y] = line
        elif kind == 1:
            rows[y] = np.cumsum(line.reshape(-1, bpp), axis=0, dtype=np.uint8).reshape(-1)
        elif kind == 2:
            rows[y] = line + prior
        elif kind in (3, 4):
            rows[y] = np.frombuffer(_unfilter_sequential(kind, line.tobytes(), prior.tobytes(), bpp), np.uint8)
        else:
            raise ImageFileError(f"{path}: row {y} has an unknown PNG filter ({kind})")
        prior = rows[y]
    return rows


def _unfilter_sequential(kind, line, prior, bpp):
    row = bytearray(line)
    for i in range(len(row)):
        a = row[i - bpp] if i >= bpp else 0
        b = prior[i]
        if kind == 3:  # Average
            row[i] = (row[i] + (a + b) // 2) & 255
            continue
        c = prior[i - bpp] if i >= bpp else 0  # Paeth
        p = a + b - c
        pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
        row[i] = (row[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    return bytes(row)
